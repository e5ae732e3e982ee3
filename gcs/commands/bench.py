"""``gcs bench tables|plants|speed``: benchmarks that print figures (and write CSV/Markdown)."""

from __future__ import annotations

from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its figures")
    bsub = p.add_subparsers(dest="bench", required=True, metavar="BENCH")
    t = bsub.add_parser("tables", help="Tables I-IV of the paper on the seeded generator")
    t.add_argument("--seeds", type=int, default=3, help="scenarios per cell (default 3)")
    t.add_argument("--spiral-finish", default="none", choices=("none", "close", "core"))
    t.add_argument(
        "--independent-cells",
        action="store_true",
        help="draw every cell on its own, as the paper seems to have done",
    )
    t.add_argument("--out", default="bench_out", help="directory for tables.csv / tables.md")
    t.set_defaults(func=_tables)
    pl = bsub.add_parser("plants", help="the 7 real plants with 1/3/5 UAVs and 5/10 m lanes")
    pl.add_argument("--assigner", default="exact", choices=("exact", "binpat"))
    pl.add_argument("--out", default="bench_out")
    pl.set_defaults(func=_plants)
    s = bsub.add_parser("speed", help="planning time up to 20 UAVs x 200 regions")
    s.add_argument("--repeats", type=int, default=5)
    s.add_argument("--out", default="bench_out")
    s.set_defaults(func=_speed)
    from gcs.bench.inspection import register as _register_inspection

    _register_inspection(bsub)


def _check_positive(value: int, name: str) -> None:
    from gcs.errors import PlanningError

    if value < 1:
        raise PlanningError(f"{name} must be >= 1, got {value}", field=name)


def _tables(args) -> int:
    from gcs.bench import tables

    _check_positive(args.seeds, "--seeds")
    res = tables.run(
        seeds=args.seeds,
        finish=args.spiral_finish,
        independent=args.independent_cells,
        out=Path(args.out),
    )
    print(res["text"])
    return 0


def _plants(args) -> int:
    from gcs.bench import plants

    res = plants.run(assigner=args.assigner, out=Path(args.out))
    print(res["text"])
    return 0


def _speed(args) -> int:
    from gcs.bench import speed

    _check_positive(args.repeats, "--repeats")
    res = speed.run(repeats=args.repeats, out=Path(args.out))
    print(res["text"])
    return 0
