"""The paper's Table I: PointNet / PointNet++ x Euclidean / geodesic x dataset A / B.

All eight models train on the same split of one synthetic dataset and are tested on its
held-out captures; the table prints the paper's numbers beside ours. Extra rows (beyond the
paper) add the symmetric-aware loss, the 6-D rotation output and the footprint input frame.
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path
from typing import Callable

from gripsense.grasp.train import TrainConfig

# Test errors in degrees from the paper's Table I, keyed (architecture, loss, variant).
PAPER_TABLE1 = {
    ("pointnet", "euclidean", "A"): 29.6, ("pointnet2", "euclidean", "A"): 13.9,
    ("pointnet", "euclidean", "B"): 5.9, ("pointnet2", "euclidean", "B"): 5.8,
    ("pointnet", "geodesic", "A"): 13.2, ("pointnet2", "geodesic", "A"): 6.9,
    ("pointnet", "geodesic", "B"): 7.4, ("pointnet2", "geodesic", "B"): 5.8,
}
# (name, overrides) of the rows beyond the paper.
EXTRAS = (
    ("pointnet2 geodesic B symmetric", {"architecture": "pointnet2", "loss": "geodesic", "variant": "B", "symmetric": True}),
    ("pointnet2 6d geodesic symmetric", {"architecture": "pointnet2", "head": "6d", "loss": "geodesic", "variant": "B", "symmetric": True}),
    ("pointnet2 geodesic B symmetric footprint", {"architecture": "pointnet2", "loss": "geodesic", "variant": "B",
                                                  "symmetric": True, "input_frame": "footprint"}),
)


def combinations(extras: bool) -> list[tuple[str, dict]]:
    runs = [(f"{a} {l} {v}", {"architecture": a, "loss": l, "variant": v}) for (a, l, v) in PAPER_TABLE1]
    return runs + (list(EXTRAS) if extras else [])


def _train_one(job):
    name, overrides, base, train_path, test_path, out_dir, threads = job
    import torch

    from gripsense.grasp.dataset import GraspDataset
    from gripsense.grasp.train import train

    torch.set_num_threads(threads)
    config = replace(TrainConfig(**base), **overrides)
    result = train(config, GraspDataset.load(train_path), GraspDataset.load(test_path),
                   out_dir=Path(out_dir) / name.replace(" ", "_"),
                   progress=lambda line: print(f"[{name}] {line}", flush=True))
    return name, result.to_dict()


def run_table1(train_set, test_set, base: TrainConfig, out_dir: str | Path, jobs: int = 1, extras: bool = False,
               progress: Callable[[str], None] = print) -> dict:
    """Train every combination (in `jobs` processes) and return {name: TrainResult dict}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    train_path = train_set.save(out / "train.npz")
    test_path = test_set.save(out / "test.npz")
    runs = combinations(extras)
    threads = max(1, (os.cpu_count() or 1) // max(1, jobs))
    work = [(name, o, base.to_dict(), str(train_path), str(test_path), str(out), threads) for name, o in runs]
    results = {}
    if jobs <= 1:
        for job in work:
            progress(f"training {job[0]}")
            name, result = _train_one(job)
            results[name] = result
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_train_one, job) for job in work]
            for future in as_completed(futures):
                name, result = future.result()
                results[name] = result
                progress(f"done {name}: {result['errors']['mean_deg']:.2f}°")
    results = {name: results[name] for name, _ in runs}
    (out / "table1.json").write_text(json.dumps(results, indent=1))
    return results


def format_table1(results: dict) -> str:
    """Table I as text: ours (mean eq. 2 error, symmetric-aware in brackets) beside the paper's."""
    def cell(arch, loss, variant):
        r = results.get(f"{arch} {loss} {variant}")
        if r is None:
            return "   -   "
        e = r["errors"]
        return f"{e['mean_deg']:6.2f}° ({e['symmetric_mean_deg']:5.2f}°) [{PAPER_TABLE1[(arch, loss, variant)]:4.1f}°]"
    lines = ["Test error, mean over the test set: ours eq. 2 (symmetric-aware) [paper]",
             f"{'':10} | {'dataset A PointNet':^28} | {'dataset A PointNet++':^28} | "
             f"{'dataset B PointNet':^28} | {'dataset B PointNet++':^28}"]
    for loss in ("euclidean", "geodesic"):
        cells = [cell(a, loss, v) for v in ("A", "B") for a in ("pointnet", "pointnet2")]
        lines.append(f"{loss:10} | " + " | ".join(f"{c:^28}" for c in cells))
    for name, _ in EXTRAS:
        if name in results:
            e = results[name]["errors"]
            lines.append(f"beyond the paper, {name}: {e['mean_deg']:.2f}° (symmetric-aware {e['symmetric_mean_deg']:.2f}°, "
                         f"median {e['median_deg']:.2f}°)")
    return "\n".join(lines)


def plot_table1_curves(results: dict, path: str | Path) -> Path:
    """Fig. 7 / Fig. 8 style: per dataset variant, one panel per architecture."""
    from gripsense.grasp.plots import plot_loss_curves

    curves = {name: r["history"] for name, r in results.items()}
    panels = {}
    for variant in ("A", "B"):
        for arch, label in (("pointnet", "PointNet"), ("pointnet2", "PointNet++")):
            panels[f"dataset {variant}, {label}"] = [n for n in curves if n.split()[0] == arch and n.split()[2] == variant]
    return plot_loss_curves(curves, path, "Training loss (Fig. 7: dataset A, Fig. 8: dataset B)", panels)
