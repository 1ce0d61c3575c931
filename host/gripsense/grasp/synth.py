"""Annotated grasp data from the synthetic camera: the perception stack's renders, our rule.

Each capture places one catalogue object at a seeded random pose on the table, looks at it
from a seeded eye-in-hand viewpoint (overhead, tilted up to `max_tilt_rad`), deprojects the
object's mask into a base-frame cloud and labels it with `annotate`. The five objects take
turns so that every object has the same number of captures.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from gripsense.errors import InputError
from gripsense.grasp.annotate import annotate
from gripsense.grasp.dataset import MIN_POINTS, GraspDataset, resample
from gripsense.objects import OBJECTS, get_object

MAX_TILT_RAD = 0.35
_MAX_TRIES = 10


def synthesize(captures: int, seed: int, num_points: int = 1024, objects=None, noise: bool = True,
               max_tilt_rad: float = MAX_TILT_RAD, progress: Callable[[str], None] | None = None) -> GraspDataset:
    """`captures` annotated clouds (not yet augmented), reproducible from `seed`."""
    from gripsense.camera.synthetic import SyntheticCamera, overhead_view, random_placement
    from gripsense.perception.pointcloud import object_cloud

    if captures < 1:
        raise InputError(f"captures must be at least 1, got {captures}")
    specs = [get_object(n) for n in (objects or OBJECTS)]
    rng = np.random.default_rng(seed)
    clouds, quats, positions, names, orders = [], [], [], [], []
    started = last = time.perf_counter()
    for i in range(captures):
        spec = specs[i % len(specs)]
        for _ in range(_MAX_TRIES):
            placement = random_placement(spec, rng)
            view = overhead_view(placement.x_m, placement.y_m, height_m=max(0.35, spec.top_height_m + 0.25),
                                 tilt_rad=float(rng.uniform(0.0, max_tilt_rad)),
                                 azimuth_rad=float(rng.uniform(-0.5, 0.5)))
            camera = SyntheticCamera(placement, view, seed=int(rng.integers(2**31)), noise=noise)
            frame = camera.capture()
            cloud = object_cloud(frame, frame.truth.mask, view)
            if len(cloud) >= MIN_POINTS:
                break
        else:
            raise InputError(f"synthetic camera saw fewer than {MIN_POINTS} points of {spec.name} "
                             f"{_MAX_TRIES} times; check the camera model")
        label = annotate(placement)
        clouds.append(resample(cloud, num_points, rng))
        quats.append(label.quaternion_wxyz)
        positions.append(label.position_m)
        names.append(spec.name)
        orders.append(label.yaw_order)
        now = time.perf_counter()
        if progress is not None and (now - last > 5.0 or i + 1 == captures):
            last = now
            progress(f"capture {i + 1}/{captures} ({now - started:.0f} s)")
    m = len(clouds)
    meta = {"generator": "gripsense.grasp.synth", "seed": seed, "captures": captures, "num_points": num_points,
            "noise": noise, "max_tilt_rad": max_tilt_rad, "objects": [s.name for s in specs]}
    return GraspDataset(np.array(clouds, dtype=np.float32), np.array(quats), np.array(positions),
                        np.array(names), np.array(orders), np.arange(m), np.zeros(m), meta=meta)
