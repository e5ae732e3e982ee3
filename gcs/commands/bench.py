"""``gcs bench tables|plants|speed|inspection|operations``: benchmarks that print figures (and write
CSV/Markdown/JSON)."""

from __future__ import annotations

from pathlib import Path

from gcs.commands.options import add_flight_options, flight_settings, overlap_help


def register(sub) -> None:
    """Add ``gcs bench tables|plants|speed|inspection|operations`` to the CLI."""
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
    o = bsub.add_parser(
        "operations", help="the 7 plants flown in sorties (endurance, reserve, item capacity)"
    )
    o.add_argument("--uavs", type=int, default=3)
    o.add_argument("--endurance-min", type=float, default=25.0, help="usable minutes at cruise")
    o.add_argument("--reserve", type=float, default=0.2, help="fraction kept at landing")
    o.add_argument("--max-items", type=int, default=700, help="mission items per upload")
    o.add_argument("--swap-min", type=float, default=3.0, help="battery swap, minutes")
    o.add_argument("--speed", type=float, default=5.0, help="cruise, m/s")
    o.add_argument("--assigner", choices=("both", "exact", "binpat"), default="both")
    o.add_argument("--out", default="bench_out")
    o.add_argument("--no-progress", action="store_true")
    o.add_argument("--fly", action="store_true", help="fly one plant end to end, with faults")
    o.add_argument("--plant", default="West Kingsmill", help="--fly: the plant (name or index)")
    o.add_argument("--speedup", type=float, default=30.0, help="--fly: sim time / wall time")
    o.add_argument("--scenarios", default="fault-free,battery,crash,link", help="--fly: which")
    o.add_argument("--fly-timeout", type=float, default=1800.0,
                   help="--fly: wall seconds each scenario may fly")  # fmt: skip
    o.set_defaults(func=_operations)
    i = bsub.add_parser("inspection", help="fly a thermal inspection of a plant on the emulator")
    i.add_argument("--plant", default="West Kingsmill", help="bundled plant (name part or index)")
    i.add_argument("--regions", help="comma-separated region ids to fly (default: all)")
    i.add_argument("--uavs", type=int, default=3)
    i.add_argument("--defects", type=int, default=12, help="seeded defects")
    i.add_argument("--speedup", type=float, default=20.0, help="emulator sim time / wall time")
    i.add_argument("--camera", default="boson640", help="camera preset (gcs.planning.camera)")
    add_flight_options(i, speed=False)
    i.add_argument("--overlap", metavar="SIDE,FRONT", help=overlap_help())
    i.add_argument("--seed", type=int, default=1)
    i.add_argument("--gps-noise", action="store_true", help="noisy GPS in the emulator")
    i.add_argument("--gps-bias", type=float, metavar="M", help="emulator GPS bias, m (1 sigma)")
    i.add_argument("--clutter", action="store_true", help="glints, cloud shadows, warm ground")
    i.add_argument(
        "--conditions", action="store_true", help="clean, GPS bias 2 m, clutter, both: side by side"
    )
    i.add_argument("--repeat", type=int, default=1, metavar="N",
                   help="--conditions: fly each N times, report the spread")  # fmt: skip
    i.add_argument("--replay", metavar="DIR",
                   help="--conditions: score the flights stored in DIR again")  # fmt: skip
    i.add_argument("--timeout", type=float, default=1800.0, help="seconds for the flight")
    i.add_argument("--out", default="bench_out/inspection")
    i.add_argument("--no-progress", action="store_true")
    i.set_defaults(func=_inspection)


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


def _operations(args) -> int:
    from gcs.bench import operations
    from gcs.planning.vehicle import VehicleProfile

    _check_positive(args.uavs, "--uavs")
    profile = VehicleProfile.from_dict(
        {
            "speed": args.speed, "endurance_min": args.endurance_min, "reserve": args.reserve,
            "max_items": args.max_items, "swap_min": args.swap_min,
        },
        field="options.vehicle",
    )  # fmt: skip
    if args.fly:  # the flying part: gcs serve + sim-vehicle, fault-free and with faults
        from gcs.bench import operations_fly

        _check_positive(args.speedup, "--speedup")
        _check_positive(args.fly_timeout, "--fly-timeout")
        scenarios = tuple(x.strip() for x in args.scenarios.split(",") if x.strip())
        if bad := [x for x in scenarios if x not in operations_fly.SCENARIOS]:
            from gcs.errors import PlanningError

            known = ", ".join(operations_fly.SCENARIOS)
            raise PlanningError(f"unknown scenario {', '.join(bad)}; known: {known}", "--scenarios")
        vehicle = {k: v for k, v in profile.to_dict().items() if v is not None}
        res = operations_fly.run(
            args.plant, args.uavs, vehicle, args.speedup, Path(args.out) / "operations_fly",
            scenarios, timeout_s=args.fly_timeout,
        )  # fmt: skip
        print(res["text"])
        return 0 if all(r.get("status") == "completed" for r in res["rows"]) else 1
    assigners = ("exact", "binpat") if args.assigner == "both" else (args.assigner,)
    res = operations.run(
        profile, uavs=args.uavs, assigners=assigners, out=Path(args.out),
        progress=not args.no_progress,
    )  # fmt: skip
    print(res["text"])
    return 0 if all(r["flyable"] for r in res["rows"]) else 1


def _inspection(args) -> int:
    from gcs.bench.inspection import InspectionConfig, run
    from gcs.planning.camera import parse_overlap

    cfg = InspectionConfig(
        plant=args.plant, uavs=args.uavs, defects=args.defects, speedup=args.speedup,
        camera=args.camera, altitude=flight_settings(args).altitude,
        layer_step=flight_settings(args).layer_step, seed=args.seed,
        overlap=parse_overlap(args.overlap, "--overlap"), out=Path(args.out),
        timeout=args.timeout, gps_noise=args.gps_noise, gps_bias=args.gps_bias,
        clutter=args.clutter,
        regions=[r.strip() for r in args.regions.split(",")] if args.regions else None,
        progress=not args.no_progress,
    )  # fmt: skip
    if (args.replay or args.repeat != 1) and not args.conditions:
        from gcs.errors import PlanningError

        raise PlanningError("--repeat and --replay need it", "--conditions")
    if args.conditions and args.replay:
        from gcs.bench.conditions import replay_conditions

        fig = replay_conditions(cfg, Path(args.replay), out=Path(args.out))
    elif args.conditions:
        from gcs.bench.conditions import run_conditions

        fig = run_conditions(cfg, repeat=args.repeat)
    else:
        fig = run(cfg)
    print(fig["text"])
    return 0 if fig["complete"] else 1
