"""A COCO instance-segmentation dataset rendered by the synthetic camera, for training Mask R-CNN.

Each scene holds one to three catalogue objects at random, non-overlapping placements, a
random table colour, and an eye-in-hand view of one of them from 30-50 cm with up to 20°
of tilt. In about a third of the scenes with two or more objects the second one touches the
target or stands up to 4 mm from it (where a depth-only mask merges them). Masks are the
renderer's visible pixels of each object, as polygons.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from gripsense.camera.shapes import CUP_LIP_WIDTH_M, bounding_radius
from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view, random_placement
from gripsense.errors import InputError
from gripsense.objects import OBJECTS
from gripsense.perception.coco import mask_to_polygons, write_coco


TOUCHING_SHARE = 0.35          # share of scenes whose target has a neighbour touching or nearly touching it
TOUCH_GAP_M = (0.0, 0.004)    # the neighbour's gap: touching to 4 mm (the segmenter's hard cases)
AREA = ((0.18, 0.38), (-0.15, 0.15))


def footprint_reach_m(placement: Placement, direction_rad: float) -> float:
    """How far the object reaches from its axis along a horizontal direction (base frame), m.

    Round objects: their largest radius (a cup's rim with its lip); a box: its rotated
    rectangle's support along the direction.
    """
    spec = placement.spec
    if spec.shape == "box":
        a = direction_rad - placement.yaw_rad
        return 0.5 * (abs(np.cos(a)) * spec.size_m[0] + abs(np.sin(a)) * spec.size_m[1])
    if spec.shape == "frustum":
        return max(spec.radius_m, spec.bottom_radius_m) + CUP_LIP_WIDTH_M
    return spec.radius_m


def _touching(target: Placement, rng: np.random.Generator) -> Placement:
    """A random catalogue object beside `target`, touching it or a few millimetres from it.

    Placed along a random direction at the distance where the two footprints' reaches meet
    (exact for round objects; a box may stand a little further where corners do not meet)."""
    names = list(OBJECTS)
    spec = OBJECTS[names[int(rng.integers(len(names)))]]
    yaw = float(rng.uniform(-np.pi, np.pi))
    direction = float(rng.uniform(-np.pi, np.pi))
    gap = float(rng.uniform(*TOUCH_GAP_M))
    probe = Placement(spec, 0.0, 0.0, yaw)
    dist = footprint_reach_m(target, direction) + footprint_reach_m(probe, direction + np.pi) + gap
    return Placement(spec, target.x_m + dist * np.cos(direction), target.y_m + dist * np.sin(direction), yaw)


def _apart(p: Placement, placements: list[Placement]) -> bool:
    r = bounding_radius(p.spec)[1]
    return all(np.hypot(p.x_m - q.x_m, p.y_m - q.y_m) > r + bounding_radius(q.spec)[1] * 0.8 + 0.01
               for q in placements)


def _scene(rng: np.random.Generator):
    """(placements, camera pose, table colour) of one scene; placements[0] is the target.

    In a share of scenes (TOUCHING_SHARE) the second object touches the target or stands up
    to 4 mm from it; the others stand apart."""
    names = list(OBJECTS)
    count = int(rng.integers(1, 4))
    touching = count >= 2 and rng.random() < TOUCHING_SHARE
    placements = []
    while len(placements) < count:
        if touching and len(placements) == 1:
            placements.append(_touching(placements[0], rng))
            continue
        spec = OBJECTS[names[int(rng.integers(len(names)))]]
        p = random_placement(spec, rng, area=AREA)
        if _apart(p, placements):
            placements.append(p)
    target = placements[0]
    height = float(rng.uniform(0.30, 0.50)) + target.spec.top_height_m * 0.5
    view = overhead_view(target.x_m + rng.normal(0, 0.02), target.y_m + rng.normal(0, 0.02), height_m=height,
                         tilt_rad=float(rng.uniform(0, 0.35)), azimuth_rad=float(rng.uniform(-0.6, 0.6)))
    table = tuple(int(v) for v in rng.integers(60, 220, 3))
    return placements, view, table


def write_dataset(out: str | Path, images: int, seed: int = 0, split: str = "train",
                  progress: Callable[[int, int], None] | None = None, save_depth: bool = True) -> Path:
    """Render `images` scenes into out/split/ (images/, depth/, annotations.json); returns that folder."""
    import cv2

    if images < 1:
        raise InputError(f"image count {images} is invalid: render at least one image")
    folder = Path(out) / split
    (folder / "images").mkdir(parents=True, exist_ok=True)
    if save_depth:
        (folder / "depth").mkdir(exist_ok=True)
    names = list(OBJECTS)
    rng = np.random.default_rng([seed, zlib.crc32(split.encode())])
    image_rows, ann_rows = [], []
    for i in range(images):
        placements, view, table = _scene(rng)
        cam = SyntheticCamera(placements[0], view, seed=int(rng.integers(2 ** 31)), others=placements[1:],
                              table_rgb=table)
        frame, ids = cam.capture_instances()
        file = f"images/{i:06d}.png"
        cv2.imwrite(str(folder / file), frame.color_rgb[..., ::-1])
        if save_depth:
            cv2.imwrite(str(folder / f"depth/{i:06d}.png"), np.round(frame.depth_m * 1000).astype(np.uint16))
        image_rows.append({"id": i + 1, "file_name": file, "width": frame.intrinsics.width,
                           "height": frame.intrinsics.height})
        for k, p in enumerate(placements):
            mask = ids == k
            if mask.sum() < 20:
                continue
            ys, xs = np.nonzero(mask)
            ann_rows.append({"id": len(ann_rows) + 1, "image_id": i + 1, "category_id": names.index(p.spec.name) + 1,
                             "segmentation": mask_to_polygons(mask), "area": int(mask.sum()), "iscrowd": 0,
                             "target": k == 0,
                             "bbox": [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1),
                                      int(ys.max() - ys.min() + 1)]})
        if progress:
            progress(i + 1, images)
    write_coco(folder / "annotations.json", image_rows, ann_rows, names)
    (folder / "intrinsics.json").write_text(json.dumps(cam.intrinsics.to_dict()))
    return folder
