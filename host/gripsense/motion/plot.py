"""Plot a pick plan in 3-D: the workspace box, the pick area, the named poses, and (if run) the TCP trace."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_plan(plan, cell, path: str | Path, trajectory=None) -> Path:
    """Write a PNG of `plan` (a PickPlan); `trajectory` is an optional list of TCP positions (N, 3) in m."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ws = cell.workspace
    xs, ys, zs = ws.x_m, ws.y_m, ws.z_m
    for x in xs:  # the workspace box's edges
        for y in ys:
            ax.plot([x, x], [y, y], zs, color="0.8", lw=0.8)
        for z in zs:
            ax.plot([x, x], ys, [z, z], color="0.8", lw=0.8)
    for y in ys:
        for z in zs:
            ax.plot(xs, [y, y], [z, z], color="0.8", lw=0.8)
    pa = cell.pick_area
    ax.plot([pa.x_m[0], pa.x_m[1], pa.x_m[1], pa.x_m[0], pa.x_m[0]],
            [pa.y_m[0], pa.y_m[0], pa.y_m[1], pa.y_m[1], pa.y_m[0]], 0.0, color="tab:gray", label="pick area")
    px, py, _ = cell.place.position_m
    t = np.linspace(0, 2 * np.pi, 60)
    ax.plot(px + 0.04 * np.cos(t), py + 0.04 * np.sin(t), 0.0, color="gold", label="place")
    pts = np.array([s.pose.position_m for s in plan.steps])
    ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "o--", color="tab:blue", label="planned poses")
    for s in plan.steps[:-1]:
        ax.text(*s.pose.position_m, s.name, fontsize=8)
        ax.quiver(*s.pose.position_m, *(0.03 * s.pose.axis(2)), color="tab:red", lw=0.8)
    if trajectory is not None and len(trajectory):
        tr = np.asarray(trajectory)
        ax.plot(tr[:, 0], tr[:, 1], tr[:, 2], color="tab:green", lw=1.0, label="simulated TCP")
    ax.set_box_aspect((xs[1] - xs[0], ys[1] - ys[0], zs[1] - zs[0]))  # true proportions
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"pick plan, {plan.tool} tool ({plan.checked_poses} poses checked)")
    ax.legend(loc="upper left", fontsize=8)
    out = Path(path)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out
