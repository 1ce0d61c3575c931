"""Figures like the paper's Fig. 3: the object cloud, its candidate planes, the hull and the circle.

Each panel says the verdict and its margin in a short title, the reason in one line below the
axes, and marks in black crosses any points that stand in the tool's way above the suction point.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gripsense.vacuum.decision import VacuumDecision

PLANE_COLOURS = ("tab:green", "tab:orange", "tab:purple")


def verdict_line(decision: VacuumDecision) -> str:
    """A few words: the verdict, the circle and its margin, or what stopped the cup."""
    if decision.suitable:
        return f"vacuum, {decision.diameter_m * 100:.1f} cm ({decision.margin_m * 100:+.1f} cm)"
    plane = decision.planes[decision.chosen] if decision.chosen is not None else None
    if plane is None:
        return "no vacuum: no plane"
    causes = [word for word, key in (("blocked", "above the suction point"), ("curved", "curved"),
                                     ("off centre", "centre of mass")) if any(key in r for r in plane.reasons)]
    if decision.margin_m < 0:
        causes.insert(0, f"{decision.diameter_m * 100:.1f} cm ({decision.margin_m * 100:+.1f} cm)")
    return "no vacuum: " + ", ".join(causes or ["unsuitable"])


def _wrap(text: str, width: int) -> str:
    import textwrap
    return "\n".join(textwrap.wrap(text, width)[:4])


def draw_decision(ax, points: np.ndarray, decision: VacuumDecision, title: str | None = None,
                  max_points: int = 4000) -> None:
    """Draw on a 3-D axes: the cloud (grey), each plane's points, the chosen hull and circle."""
    rng = np.random.default_rng(0)
    pts = np.asarray(points, dtype=float)
    if len(pts) > max_points:
        pts = pts[rng.choice(len(pts), max_points, replace=False)]
    mm = 1000.0
    ax.scatter(*(pts.T * mm), s=0.3, c="0.75", depthshade=False)
    for i, plane in enumerate(decision.planes):
        face = plane.points
        if len(face) > max_points // 2:
            face = face[rng.choice(len(face), max_points // 2, replace=False)]
        ax.scatter(*(face.T * mm), s=0.6, c=PLANE_COLOURS[i % len(PLANE_COLOURS)], depthshade=False)
    if decision.chosen is not None:
        plane = decision.planes[decision.chosen]
        hull = np.vstack([plane.hull_points, plane.hull_points[:1]]) if len(plane.hull_points) else plane.hull_points
        if len(hull):
            ax.plot(*(hull.T * mm), c="k", lw=1)
        u, v, n = plane.axes
        t = np.linspace(0, 2 * np.pi, 100)
        circle = plane.grasp_point + plane.circle_radius_m * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))
        ax.plot(*(circle.T * mm), c="red" if decision.suitable else "blue", lw=2)
        tip = plane.grasp_point + 0.03 * n
        ax.plot(*(np.stack([plane.grasp_point, tip]).T * mm), c="k", lw=1.5)
    chosen = decision.planes[decision.chosen] if decision.chosen is not None else None
    if chosen is not None and len(chosen.blocking_points):
        b = chosen.blocking_points
        ax.scatter(*(b.T * mm), s=8, c="k", marker="x", depthshade=False, label="in the tool's way")
        ax.legend(fontsize=6, loc="lower left")
    head = f"{title}: " if title else ""
    ax.set_title(f"{head}{verdict_line(decision)}", fontsize=9)
    ax.text2D(0.5, 1.0, _wrap(decision.reason, 60), transform=ax.transAxes, ha="center", va="top", fontsize=6)
    ax.set_xlabel("x mm", fontsize=7)
    ax.set_ylabel("y mm", fontsize=7)
    ax.set_zlabel("z mm", fontsize=7)
    ax.tick_params(labelsize=6)
    lo, hi = pts.min(axis=0) * mm, pts.max(axis=0) * mm
    mid, half = (lo + hi) / 2, max(hi - lo) / 2 + 5
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(max(0.0, mid[2] - half), mid[2] + half)
    ax.view_init(elev=55, azim=-60)


def plot_decisions(items: Sequence[tuple[str, np.ndarray, VacuumDecision]], path: str | Path,
                   suptitle: str | None = None) -> Path:
    """One panel per (title, points, decision), saved as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(items)
    fig = plt.figure(figsize=(3.2 * n, 4.0))
    for i, (title, points, decision) in enumerate(items):
        ax = fig.add_subplot(1, n, i + 1, projection="3d")
        draw_decision(ax, points, decision, title)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
