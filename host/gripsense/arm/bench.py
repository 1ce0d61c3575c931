"""Benchmarks of the arm stack: IK speed and success, pick planning and simulated execution, hand-eye accuracy against noise."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from gripsense.arm import kinematics
from gripsense.arm.pose import Pose


def bench_ik(cell, samples: int = 200, seed: int = 0) -> dict:
    """IK from the ready seed to random downward TCP poses over the pick area (parallel tool)."""
    rng = np.random.default_rng(seed)
    tcp = cell.tool("parallel").tcp_pose()
    pa = cell.pick_area
    times, errors, failures = [], [], 0
    for _ in range(samples):
        target = Pose.from_rpy_deg([rng.uniform(*pa.x_m), rng.uniform(*pa.y_m), rng.uniform(0.01, 0.25)],
                                   [180 + rng.uniform(-25, 25), rng.uniform(-25, 25), rng.uniform(-90, 90)])
        t0 = time.perf_counter()
        try:
            sol = kinematics.inverse_kinematics(target, tcp)
        except kinematics.UnreachableError:
            failures += 1
            continue
        times.append(time.perf_counter() - t0)
        errors.append(target.distance_to(kinematics.forward_kinematics(sol.joints_rad, tcp))[0])
    t = np.array(times) * 1000
    return {"samples": samples, "failures": failures, "ik_ms_median": float(np.median(t)),
            "ik_ms_p95": float(np.percentile(t, 95)), "position_error_um_max": float(np.max(errors) * 1e6)}


def bench_plan(cell, trials: int = 10, seed: int = 0) -> dict:
    """plan_pick and simulated execution of random picks with both tools."""
    from gripsense.arm.sim import SimulatedLite6
    from gripsense.motion import execute_plan, plan_pick
    rng = np.random.default_rng(seed)
    pa = cell.pick_area
    out = {}
    for tool in ("parallel", "vacuum"):
        plan_t, exec_t, sim_t, checked, outcomes = [], [], [], [], []
        for _ in range(trials):
            z = rng.uniform(0.02, 0.06)
            grasp = Pose.from_rpy_deg([rng.uniform(*pa.x_m), rng.uniform(*pa.y_m), z], [180, 0, rng.uniform(-90, 90)])
            t0 = time.perf_counter()
            plan = plan_pick(grasp, tool, cell)
            plan_t.append(time.perf_counter() - t0)
            checked.append(plan.checked_poses)
            arm = SimulatedLite6.from_cell(cell)
            with arm:
                t0 = time.perf_counter()
                report = execute_plan(arm, plan, cell, grasp=lambda: True, release=lambda: None,
                                      seal_seen=lambda: arm.get_pose().position_m[2] <= z - 0.002)
                exec_t.append(time.perf_counter() - t0)
                sim_t.append(arm.time_s())
                outcomes.append(report.outcome)
        out[tool] = {"plan_ms_median": float(np.median(plan_t) * 1000), "poses_checked_median": float(np.median(checked)),
                     "simulated_pick_s_median": float(np.median(sim_t)),
                     "simulation_wall_s_median": float(np.median(exec_t)),
                     "placed": outcomes.count("placed"), "trials": trials}
    return out


def hand_eye_study(cell, directory, noise_levels=((0.0, 0.0, 0.0), (1.0, 0.1, 0.02), (3.0, 0.3, 0.05), (5.0, 0.5, 0.1)),
                   trials: int = 2, views: int = 15, seed: int = 0,
                   progress: Callable[[str], None] | None = None) -> list[dict]:
    """Hand-eye error against the true mount for every method, at (image gray, pose mm, pose deg) noise levels."""
    from pathlib import Path

    from scipy.spatial.transform import Rotation

    from gripsense.arm.sim import SimulatedLite6
    from gripsense.calibration.charuco import BoardSpec
    from gripsense.calibration.handeye import solve_hand_eye
    from gripsense.calibration.handeye_capture import SyntheticBoardCamera, board_on_table, capture_views, run_capture
    from gripsense.calibration.handeye_dataset import CameraModel, load_dataset
    say = progress or (lambda _m: None)
    spec = BoardSpec(7, 5, 0.03, 0.022)
    camera = CameraModel(640, 480, 615.0, 615.0, 319.5, 239.5)
    rng = np.random.default_rng(seed)
    rows = []
    for level, (gray, mm, deg) in enumerate(noise_levels):
        for trial in range(trials):
            X = np.eye(4)
            X[:3, :3] = Rotation.from_euler("xyz", rng.uniform(-3, 3, 3) + [0, 0, 90], degrees=True).as_matrix()
            X[:3, 3] = [-0.07, 0.0, -0.035] + rng.uniform(-0.005, 0.005, 3)
            board = board_on_table(spec, [0.28, rng.uniform(-0.03, 0.03)], yaw_deg=90.0)
            s = int(rng.integers(1 << 30))
            d = Path(directory) / f"level{level}_trial{trial}"
            arm = SimulatedLite6.from_cell(cell)
            with arm:
                vs = capture_views(cell, spec, camera, board, X, count=views, seed=s)
                run_capture(arm, vs, SyntheticBoardCamera(arm, spec, camera, board, X, noise_gray=gray, seed=s),
                            d, camera, spec, pose_noise=(mm, deg), seed=s + 1)
            result = solve_hand_eye(load_dataset(d))
            for name, m in result.methods.items():
                T = m.T_flange_camera
                rows.append({"image_noise_gray": gray, "pose_noise_mm": mm, "pose_noise_deg": deg, "trial": trial,
                             "method": name, "chosen": name == result.method,
                             "error_mm": float(np.linalg.norm(T[:3, 3] - X[:3, 3]) * 1000),
                             "error_deg": float(np.degrees(Rotation.from_matrix(T[:3, :3].T @ X[:3, :3]).magnitude())),
                             "residual_mm": m.residual_mm})
            chosen = [r for r in rows if r["chosen"]][-1]
            say(f"noise {gray:g} gray, {mm:g} mm, {deg:g} deg, trial {trial + 1}/{trials}: chosen {chosen['method']} "
                f"{chosen['error_mm']:.2f} mm, {chosen['error_deg']:.3f} deg")
    return rows


def plot_hand_eye_study(rows: list[dict], path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    levels = sorted({(r["image_noise_gray"], r["pose_noise_mm"], r["pose_noise_deg"]) for r in rows})
    labels = [f"{g:g} gray\n{m:g} mm, {d:g}°" for g, m, d in levels]
    methods = sorted({r["method"] for r in rows}) + ["chosen"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for key, ax, unit in (("error_mm", axes[0], "mm"), ("error_deg", axes[1], "deg")):
        for i, name in enumerate(methods):
            vals = [np.mean([r[key] for r in rows if (r["image_noise_gray"], r["pose_noise_mm"], r["pose_noise_deg"]) == lv
                             and (r["chosen"] if name == "chosen" else r["method"] == name)]) for lv in levels]
            ax.plot(range(len(levels)), vals, "o-" if name == "chosen" else ".--", lw=2.5 if name == "chosen" else 1,
                    label=name, color="k" if name == "chosen" else None)
        ax.set_xticks(range(len(levels)), labels, fontsize=8)
        ax.set_ylabel(f"error of T_flange_camera ({unit})")
        ax.set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle("hand-eye on synthetic captures: error against image and arm-pose noise")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
