"""``gcs bench tables``: Tables I-IV of the paper regenerated on the seeded generator.

Grid: k = 2..5 UAVs x M = 2..8 zones x spiral / back-and-forth, ``seeds`` scenarios per cell.
Per cell: mean C after Nelder-Mead (the paper's method), C with equal weights, C exact, the
lower bound, CV, the minimum coverage, beside the paper's values.
"""

from __future__ import annotations

import csv
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from gcs.bench.generator import gen_scenario
from gcs.planning.planner import plan
from gcs.planning.types import PlanOptions

KS = (2, 3, 4, 5)
MS = (2, 3, 4, 5, 6, 7, 8)
# Paper Tables I-IV, rows M = 2..8.
PAPER_C = {
    (2, "SP"): (2572.35, 2629.95, 3330.61, 3429.97, 3457.27, 3928.27, 5268.29),
    (2, "BF"): (2785.59, 2988.90, 3281.44, 3502.74, 3636.47, 4129.97, 5256.78),
    (3, "SP"): (1212.56, 1529.81, 2167.11, 2494.25, 2415.82, 2918.46, 2908.79),
    (3, "BF"): (1285.98, 1617.01, 2268.72, 2546.90, 2494.04, 3053.34, 3168.43),
    (4, "SP"): (869.04, 1293.42, 1744.01, 1945.91, 2332.11, 2038.00, 2450.55),
    (4, "BF"): (969.28, 1438.28, 1742.09, 2239.52, 2498.55, 2071.84, 2702.15),
    (5, "SP"): (745.19, 1155.99, 1502.00, 1735.04, 1747.21, 1540.86, 2292.69),
    (5, "BF"): (840.85, 1271.96, 1516.71, 1667.34, 1915.74, 1635.14, 2611.43),
}
PAPER_CV = {
    (2, "SP"): (0.28, 0.29, 3.63, 3.21, 2.67, 0.38, 0.14),
    (2, "BF"): (2.03, 0.12, 4.23, 0.09, 2.08, 0.14, 0.16),
    (3, "SP"): (2.15, 5.11, 2.20, 0.32, 0.43, 0.23, 0.21),
    (3, "BF"): (0.57, 9.88, 3.75, 2.03, 2.01, 2.93, 0.30),
    (4, "SP"): (1.51, 0.97, 9.96, 0.38, 0.38, 0.38, 0.31),
    (4, "BF"): (3.79, 5.10, 5.70, 5.08, 2.88, 4.46, 1.48),
    (5, "SP"): (2.60, 0.67, 3.80, 5.09, 6.34, 0.39, 0.29),
    (5, "BF"): (8.10, 1.81, 3.62, 5.72, 4.94, 0.77, 4.16),
}
PATTERN_OF = {"SP": "spiral", "BF": "boustrophedon"}


@dataclass
class Cell:
    k: int
    m: int
    pat: str
    c_nm: float
    c_w0: float
    c_exact: float
    lower_bound: float
    split_lb: float
    cv: float
    coverage: float
    paper_c: float
    paper_cv: float


def run_cell(k: int, m: int, pat: str, seeds: int, finish: str, independent: bool) -> Cell:
    vals: dict[str, list[float]] = {
        key: [] for key in ("c_nm", "c_w0", "c_exact", "lb", "split", "cv", "cov")
    }
    for seed in range(seeds):
        opts = PlanOptions(pattern=PATTERN_OF[pat], assigner="binpat", spiral_finish=finish)
        sc = gen_scenario(seed, k, m, independent=independent, options=opts)
        p = plan(sc)
        vals["c_nm"].append(p.cost)
        vals["c_w0"].append(float(p.info["cost_w0"]))
        vals["c_exact"].append(p.split_lower_bound)  # the exact split of the same route
        vals["lb"].append(p.lower_bound)
        vals["split"].append(p.split_lower_bound)
        vals["cv"].append(p.cv)
        vals["cov"].append(min(p.coverage.values()))
    mean = {key: statistics.fmean(v) for key, v in vals.items()}
    return Cell(
        k,
        m,
        pat,
        mean["c_nm"],
        mean["c_w0"],
        mean["c_exact"],
        mean["lb"],
        mean["split"],
        mean["cv"],
        min(vals["cov"]),
        PAPER_C[(k, pat)][MS.index(m)],
        PAPER_CV[(k, pat)][MS.index(m)],
    )


def run(
    seeds: int = 3,
    finish: str = "none",
    independent: bool = False,
    out: Path | None = None,
    ks=KS,
    ms=MS,
    progress: bool = True,
) -> dict:
    jobs = [(k, m, pat) for k in ks for m in ms for pat in ("SP", "BF")]
    cells: dict[tuple[int, int, str], Cell] = {}
    for k, m, pat in tqdm(jobs, desc="tables", unit="cell", disable=not progress, file=sys.stderr):
        cells[(k, m, pat)] = run_cell(k, m, pat, seeds, finish, independent)
    summary = summarise(cells, ks, ms)
    text = render(cells, summary, ks, ms, seeds, finish)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_csv(cells, out / "tables.csv")
        (out / "tables.md").write_text(text)
        plot(cells, ks, ms, out / "tables.png")
    return {"cells": cells, "summary": summary, "text": text}


def plot(cells, ks, ms, path: Path) -> None:
    """C per zone count for each fleet size: ours (lines) beside the paper (markers)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(ks), figsize=(4 * len(ks), 3.6), sharey=False, squeeze=False)
    for ax, k in zip(axes[0], ks, strict=True):
        for pat, colour in (("SP", "#1f77b4"), ("BF", "#d62728")):
            ours = [cells[(k, m, pat)].c_nm for m in ms]
            paper = [cells[(k, m, pat)].paper_c for m in ms]
            label = "spiral" if pat == "SP" else "back-and-forth"
            ax.plot(ms, ours, "-", color=colour, label=f"{label} (ours)")
            ax.plot(ms, paper, "o", color=colour, mfc="none", label=f"{label} (paper)")
        ax.set_title(f"{k} UAVs")
        ax.set_xlabel("zones")
        ax.grid(True, linewidth=0.3)
    axes[0][0].set_ylabel("mission cost C (m)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def summarise(cells, ks, ms) -> dict:
    ratios, wins, cv_sp, cv_bf, exact_ok, gap = [], 0, [], [], True, []
    paper_ratios = []
    for k in ks:
        for m in ms:
            sp, bf = cells[(k, m, "SP")], cells[(k, m, "BF")]
            ratios.append(sp.c_nm / bf.c_nm)
            paper_ratios.append(sp.paper_c / bf.paper_c)
            wins += sp.c_nm < bf.c_nm
            cv_sp.append(sp.cv)
            cv_bf.append(bf.cv)
            for c in (sp, bf):
                exact_ok &= c.c_exact <= c.c_nm + 1e-6
                gap.append(c.c_exact / c.lower_bound)
    return {
        "cells": len(ratios),
        "mean_ratio": statistics.fmean(ratios),
        "paper_mean_ratio": statistics.fmean(paper_ratios),
        "spiral_wins": wins,
        "mean_cv_sp": statistics.fmean(cv_sp),
        "mean_cv_bf": statistics.fmean(cv_bf),
        "exact_never_worse": exact_ok,
        "mean_exact_over_lb": statistics.fmean(gap),
    }


def render(cells, summary, ks, ms, seeds: int, finish: str) -> str:
    lines = [f"# Tables I-IV regenerated ({seeds} seeds per cell, spiral_finish={finish})", ""]
    lines.append(
        "C = max_k c^k (m) after Nelder-Mead; paper value in brackets; cov = minimum "
        "region coverage (square footprint); CV in %, population SD."
    )
    lines.append("")
    for k in ks:
        lines.append(f"## {k} UAVs")
        lines.append("")
        lines.append(
            "| zones | SP C [paper] | B&F C [paper] | SP/B&F [paper] | SP CV [paper] | "
            "B&F CV [paper] | SP cov | B&F cov | SP C(w0) | SP C exact | SP LB |"
        )
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for m in ms:
            sp, bf = cells[(k, m, "SP")], cells[(k, m, "BF")]
            lines.append(
                f"| {m} | {sp.c_nm:.1f} [{sp.paper_c:.1f}] | {bf.c_nm:.1f} [{bf.paper_c:.1f}] | "
                f"{sp.c_nm / bf.c_nm:.3f} [{sp.paper_c / bf.paper_c:.3f}] | "
                f"{sp.cv:.2f} [{sp.paper_cv:.2f}] | {bf.cv:.2f} [{bf.paper_cv:.2f}] | "
                f"{sp.coverage * 100:.1f} % | {bf.coverage * 100:.1f} % | {sp.c_w0:.1f} | "
                f"{sp.c_exact:.1f} | {sp.lower_bound:.1f} |"
            )
        lines.append("")
    s = summary
    lines += [
        "## Summary",
        "",
        f"- mean SP/B&F cost ratio: {s['mean_ratio']:.3f} (paper {s['paper_mean_ratio']:.3f}, "
        "stated 0.943)",
        f"- cells spiral wins: {s['spiral_wins']} of {s['cells']} (paper 24 of 28)",
        f"- mean CV: SP {s['mean_cv_sp']:.2f} %, B&F {s['mean_cv_bf']:.2f} % "
        "(paper 1.94 % / 3.14 %)",
        f"- exact split never worse than BINPAT + Nelder-Mead: {s['exact_never_worse']}",
        f"- mean C exact / lower bound: {s['mean_exact_over_lb']:.3f}",
    ]
    return "\n".join(lines) + "\n"


def write_csv(cells, path: Path) -> None:
    fields = list(Cell.__dataclass_fields__)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for c in cells.values():
            w.writerow([getattr(c, f) for f in fields])
