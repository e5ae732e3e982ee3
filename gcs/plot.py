"""Plan figures like the paper's Figs. 4-5: regions, each UAV's path in its own colour, starts."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from gcs.planning.types import Plan, Scenario

COLOURS = [
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
]


def uav_colour(index: int) -> str:
    return COLOURS[index % len(COLOURS)]


def plot_plan(scenario: Scenario, plan: Plan, path, title: str | None = None) -> None:
    """Write a PNG of ``plan`` over ``scenario`` to ``path``."""
    fig, ax = plt.subplots(figsize=(9, 8))
    for region in scenario.regions:
        x, y = region.shape.exterior.xy
        ax.fill(x, y, facecolor="#e8eef7", edgecolor="#444444", linewidth=1.0, zorder=1)
        c = region.shape.representative_point()
        cov = plan.coverage.get(region.id)
        label = f"{region.id}" + (f"\n{cov * 100:.1f}%" if cov is not None else "")
        ax.text(c.x, c.y, label, ha="center", va="center", fontsize=7, color="#333333", zorder=4)
    for i, u in enumerate(plan.uavs):
        colour = uav_colour(i)
        sx, sy = u.start
        ax.plot([sx], [sy], marker="^", color=colour, markersize=9, zorder=5)
        if not u.waypoints:
            continue
        xs = [sx] + [p[0] for p in u.waypoints]
        ys = [sy] + [p[1] for p in u.waypoints]
        ax.plot(xs[:2], ys[:2], linestyle=":", color=colour, linewidth=1.0, zorder=2)
        ax.plot(
            xs[1:], ys[1:], color=colour, linewidth=1.2, zorder=3, label=f"{u.id}: {u.cost:.0f} m"
        )
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.grid(True, linewidth=0.3, alpha=0.5)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(
        title
        or (
            f"{plan.pattern} / {plan.assigner}: C = {plan.cost:.1f} m, CV = {plan.cv:.2f} %, "
            f"C/LB = {plan.cost / plan.lower_bound:.3f}"
            if plan.lower_bound > 0
            else f"{plan.pattern} / {plan.assigner}: C = {plan.cost:.1f} m"
        ),
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
