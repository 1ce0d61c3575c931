"""`gripsense bench perception`: per-frame latency of each perception stage, and Open3D side by side.

Frames are 640x480 synthetic D435i renders of the five objects (rendering is not timed).
Mask R-CNN is timed with untrained weights, which cost the same as trained ones. Open3D is
optional (pip install open3d): its segment_plane and remove_statistical_outlier run on the
same 20,000-point box cloud as gripsense's RANSAC and outlier filter, with the same
threshold and confidence, each pair of calls interleaved so both see the same load; the
kept sets are compared (Jaccard) and the speed ratio printed.
"""

from __future__ import annotations

import time

import numpy as np

from gripsense.camera.synthetic import scene_camera
from gripsense.objects import OBJECTS
from gripsense.perception.depth_segment import depth_segment
from gripsense.perception.geometry import ransac_plane, statistical_inliers
from gripsense.perception.pointcloud import object_cloud
from gripsense.vacuum import VacuumParams, check


def _timed(fn, repeat: int) -> tuple[float, float, object]:
    """(median, 90th percentile) seconds of `repeat` calls, and the last result."""
    times, result = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), float(np.percentile(times, 90)), result


def _row(name: str, median: float, p90: float, note: str = "") -> None:
    print(f"  {name:<38} {median * 1e3:9.1f} ms  (p90 {p90 * 1e3:7.1f})  {note}", flush=True)


def _jaccard(a: np.ndarray, b: np.ndarray) -> float:
    a, b = set(map(int, a)), set(map(int, b))
    return len(a & b) / max(1, len(a | b))


def run_bench(frames: int = 5, maskrcnn: str = "both", open3d: bool = False, seed: int = 0,
              threads: int | None = None) -> dict:
    import torch

    if threads:
        torch.set_num_threads(threads)
    threads = torch.get_num_threads()
    print(f"perception benchmark: 640x480 synthetic frames, {frames} per object, torch threads {threads}", flush=True)
    scenes = {name: [scene_camera(name, seed * 1000 + k).capture() for k in range(frames)] for name in OBJECTS}
    results: dict = {}

    print("mask", flush=True)
    all_frames = [f for fs in scenes.values() for f in fs]
    it = iter(all_frames * 2)
    med, p90, _ = _timed(lambda: depth_segment(next(it)), len(all_frames))
    _row("depth segmenter", med, p90)
    results["depth_segmenter_s"] = med
    if maskrcnn != "none":
        from gripsense.perception.detector import Detector, build_model

        archs = ("light", "r50") if maskrcnn == "both" else (maskrcnn,)
        for arch in archs:
            torch.manual_seed(0)
            det = Detector(build_model(arch, len(OBJECTS) + 1), list(OBJECTS), arch)
            img = all_frames[0].color_rgb
            det.predict(img, 0.99)   # warm-up
            med, p90, _ = _timed(lambda: det.predict(img, 0.99), 3 if arch == "light" else 2)
            _row(f"Mask R-CNN {arch} ({det.model.transform.min_size[0]} px)", med, p90)
            results[f"maskrcnn_{arch}_s"] = med

    print("point cloud (mask ∩ depth -> base frame)", flush=True)
    clouds = {}
    for name, fs in scenes.items():
        f = fs[0]
        med, p90, pts = _timed(lambda: object_cloud(f, f.truth.mask, f.truth.T_base_camera), 20)
        clouds[name] = [object_cloud(g, g.truth.mask, g.truth.T_base_camera) for g in fs]
        _row(name, med, p90, f"{len(pts)} points")
        results[f"cloud_{name}_s"] = med

    print("vacuum decision (up to 3 planes)", flush=True)
    for name, cs in clouds.items():
        it = iter(cs)
        med, p90, d = _timed(lambda: check(next(it)), len(cs))
        _row(name, med, p90, f"{len(d.planes)} planes, {'vacuum' if d.suitable else 'jaw'} {d.diameter_m * 100:.2f} cm")
        results[f"vacuum_{name}_s"] = med

    print("frame to decision (depth segmenter + cloud + vacuum check)", flush=True)
    for name, fs in scenes.items():
        it = iter(fs)

        def whole():
            f = next(it)
            return check(object_cloud(f, depth_segment(f), f.truth.T_base_camera))
        med, p90, d = _timed(whole, len(fs))
        _row(name, med, p90, f"{'vacuum' if d.suitable else 'jaw'} {d.diameter_m * 100:.2f} cm")
        results[f"total_{name}_s"] = med

    params = VacuumParams()
    rng = np.random.default_rng(seed)
    # A box seen obliquely (top and two sides), so that the top holds only part of the cloud.
    oblique = scene_camera("box", seed, tilt_rad=0.6).capture()
    box = object_cloud(oblique, oblique.truth.mask, oblique.truth.T_base_camera)
    cloud = box[rng.choice(len(box), min(20000, len(box)), replace=False)]
    print(f"plane fit and outlier removal on the same {len(cloud)}-point oblique box cloud "
          f"(threshold {params.ransac_distance_m * 1e3:.1f} mm)", flush=True)
    med, p90, plane = _timed(lambda: ransac_plane(cloud, params.ransac_distance_m, 0, params.ransac_confidence), 20)
    _row("gripsense RANSAC, adaptive + refit", med, p90,
         f"{plane.iterations} iterations, {len(plane.inliers)} inliers, "
         f"normal error {np.degrees(np.arccos(min(1, abs(plane.normal[2])))):.2f} deg")
    results["ransac_adaptive_s"] = med
    med, p90, forced = _timed(lambda: ransac_plane(cloud, params.ransac_distance_m, 0, max_iterations=1000, adaptive=False), 3)
    _row("gripsense RANSAC, 1000 hypotheses", med, p90, f"{len(forced.inliers)} inliers")
    results["ransac_1000_s"] = med
    med, p90, keep = _timed(lambda: statistical_inliers(cloud, params.outlier_neighbours, params.outlier_std_ratio), 10)
    _row("gripsense outliers (k=20, 2 sd)", med, p90, f"kept {int(keep.sum())} of {len(cloud)}")
    results["outliers_s"] = med
    from gripsense.perception.cloud_filter import clean_object_cloud
    med, p90, cleaned = _timed(lambda: clean_object_cloud(cloud), 10)
    _row("gripsense whole-cloud filter", med, p90, f"kept {len(cleaned.points)}")
    results["cloud_filter_s"] = med

    if open3d:
        try:
            import open3d as o3d
        except ImportError:
            print("  open3d is not installed: pip install open3d (for this benchmark only)", flush=True)
            return results
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud))
        print(f"side by side with Open3D {o3d.__version__}, the same cloud and parameters, runs interleaved "
              "(so both see the same load)", flush=True)
        pairs = (
            ("RANSAC, adaptive + refit",
             lambda: ransac_plane(cloud, params.ransac_distance_m, 0, params.ransac_confidence).inliers,
             lambda: np.asarray(pcd.segment_plane(params.ransac_distance_m, 3, 1000,
                                                  probability=params.ransac_confidence)[1]), 20, "ransac_adaptive"),
            ("RANSAC, 1000 hypotheses",
             lambda: ransac_plane(cloud, params.ransac_distance_m, 0, max_iterations=1000, adaptive=False).inliers,
             lambda: np.asarray(pcd.segment_plane(params.ransac_distance_m, 3, 1000, probability=1.0)[1]), 3,
             "ransac_1000"),
            ("statistical outlier removal (k=20, 2 sd)",
             lambda: np.nonzero(statistical_inliers(cloud, params.outlier_neighbours, params.outlier_std_ratio))[0],
             lambda: np.asarray(pcd.remove_statistical_outlier(params.outlier_neighbours, params.outlier_std_ratio)[1]),
             15, "outliers"),
        )
        for name, ours, theirs, repeat, key in pairs:
            t_ours, t_theirs = [], []
            for _ in range(repeat):
                a = time.perf_counter()
                mine = ours()
                b = time.perf_counter()
                other = theirs()
                c = time.perf_counter()
                t_ours.append(b - a)
                t_theirs.append(c - b)
            mo, mt = float(np.median(t_ours)), float(np.median(t_theirs))
            print(f"  {name:<40} gripsense {mo * 1e3:7.1f} ms  Open3D {mt * 1e3:7.1f} ms  "
                  f"ratio {mt / mo:4.2f}x  kept-set Jaccard {_jaccard(mine, other):.3f}", flush=True)
            results[f"open3d_{key}_s"] = mt
            results[f"{key}_interleaved_s"] = mo
            results[f"{key}_speedup_vs_open3d"] = mt / mo
            results[f"{key}_jaccard_vs_open3d"] = _jaccard(mine, other)
    return results
