"""How well the clearing loop's segmentation separates a scene into its objects, against the world's truth.

`python -m gripsense.clearing.segbench [--seeds 100-129] [--objects 5 8] [--splitters colour,shape]
[--cache DIR] [--json]`: for each seed a scene is generated (`generate_scene`, its size
`scene_objects(seed, lo, hi)`), the camera captures it from the initial pose as the clearing loop does
(`loop._capture`: the realistic profile's camera errors and noise), and each splitter's segments
are scored against the render's owner map (which body each pixel shows). Per visible object
(at least `MIN_VISIBLE_PX` pixels of it in view), in this order:

- correct: one segment has IoU > 0.5 with it (strictly: a segment holding two objects of one size
  has IoU 0.5 with each, and is no match for either; above 0.5 a segment matches one object at most);
- merged: a segment holds at least half of it and at least half of another object;
- split: the segments that are mostly it (>= half their pixels) together hold at least half of it;
- missed: otherwise (no segment holds half of it).

`extra` counts segments that are mostly table or no object's (noise read as an object).
`--one-colour` paints every object of the same scenes one colour (`one_colour`), so touching objects
differ by shape alone (three paper cups). `--cache DIR` keeps each generated scene (its scene file)
and captured view (pickles), so reruns skip the MuJoCo drop.
"""

from __future__ import annotations

import argparse
import json
import pickle
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from gripsense.pipeline.perceive import MIN_MASK_PIXELS

IOU_CORRECT = 0.5
MIN_VISIBLE_PX = MIN_MASK_PIXELS    # the segmenter's own smallest object
OUTCOMES = ("correct", "merged", "split", "missed")


def scene_objects(seed: int, lo: int, hi: int) -> int:
    """The scene size for `seed`, drawn in [lo, hi] from the seed itself (repeatable)."""
    return int(np.random.default_rng([seed, 16, 5]).integers(lo, hi + 1))


ONE_COLOUR_RGB = (200, 200, 205)   # --one-colour: every object painted this (white paper cups)


def _scene(seed: int, n: int, cell, cache: Path | None):
    """Generated scene `seed` (kept as a pickle: a small pick area may leave fewer objects than a
    scene file takes)."""
    from gripsense.clearing.scene import generate_scene
    path = cache / f"scene-{seed}-{n}.pkl" if cache is not None else None
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    scene = generate_scene(n, seed, cell)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(scene))
    return scene


def one_colour(scene):
    """The same scene with every object painted ONE_COLOUR_RGB: touching objects then differ by shape
    alone (colour decides nothing in the world's physics, so the objects lie exactly as before)."""
    from dataclasses import replace
    return replace(scene, objects=tuple(replace(o, spec=replace(o.spec, colour_rgb=ONE_COLOUR_RGB))
                                        for o in scene.objects))


def scene_view(seed: int, n: int, cell, cache: Path | None = None, painted: bool = False):
    """(frame, T_base_camera, owner, names) of generated scene `seed` with `n` objects (all one colour
    when `painted`), seen from the initial pose as `gripsense clear --sim --seed seed` first sees it."""
    path = cache / f"view-{seed}-{n}{'-one' if painted else ''}.pkl" if cache is not None else None
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    scene = _scene(seed, n, cell, cache)
    view = view_of(one_colour(scene) if painted else scene, cell, seed)
    if path is not None:
        path.write_bytes(pickle.dumps(view))
    return view


def view_of(scene, cell, seed: int):
    """(frame, T_base_camera, owner, names): `scene` captured from the initial pose as the clearing
    loop first captures it (`loop._capture`); owner k shows names[k - 1]."""
    from gripsense.clearing.loop import _capture
    from gripsense.clearing.rig import ClearingRig
    from gripsense.pipeline.pick import PickOptions
    from gripsense.pipeline.stages import Progress
    with ExitStack() as stack:
        rig = ClearingRig(cell, scene, stack, seed=seed)
        frame, T, owner = _capture(rig, PickOptions(sim=True, seed=seed, quiet=True), Progress(True))
        names = [scene.objects[k].name for k in rig.order]
    return frame, T, owner, names


def score(masks: list[np.ndarray], owner: np.ndarray) -> dict:
    """Per visible object of `owner` (1..K; 0 table, -1 nothing), which outcome `masks` give it (see the module docstring)."""
    ids = [k for k in range(1, int(owner.max(initial=0)) + 1) if int((owner == k).sum()) >= MIN_VISIBLE_PX]
    n_obj = int(owner.max(initial=0)) + 2
    # overlap[s, k + 1]: pixels of segment s showing body k (k = -1 nothing, 0 table)
    overlap = np.array([np.bincount(owner[m] + 1, minlength=n_obj) for m in masks]).reshape(len(masks), n_obj)
    sizes = overlap.sum(axis=1)
    areas = np.array([int((owner == k).sum()) for k in ids])
    halves = overlap[:, np.array(ids, int) + 1] * 2 >= areas if ids else np.zeros((len(masks), 0), bool)
    counts = dict.fromkeys(OUTCOMES, 0)
    per_object = {}
    for k in ids:
        area = int(areas[ids.index(k)])
        inter = overlap[:, k + 1]
        iou = inter / np.maximum(sizes + area - inter, 1)
        mostly = inter * 2 >= sizes
        if (iou > IOU_CORRECT).any():
            outcome = "correct"
        elif (halves[:, ids.index(k)] & (halves.sum(axis=1) > 1)).any():
            outcome = "merged"
        elif inter[mostly].sum() * 2 >= area:
            outcome = "split"
        else:
            outcome = "missed"
        counts[outcome] += 1
        per_object[k] = outcome
    extra = int(sum(1 for s in range(len(masks)) if overlap[s, :2].sum() * 2 > sizes[s]))
    return {"objects": len(ids), **counts, "extra": extra, "per_object": per_object}


def splitters() -> dict:
    """The splitters compared: the old one (rg-chromaticity edges only) and the shape splitter on top of it."""
    from gripsense.clearing import choose as ch
    from gripsense.clearing import split as sp
    return {"colour": ch.colour_masks, "shape": sp.object_masks}


def run(seeds: list[int], lo: int, hi: int, names: list[str], cache: Path | None = None, painted: bool = False,
        say=print) -> dict:
    from gripsense.config.cell import load_cell
    cell = load_cell(None)
    fns = splitters()
    total = {s: dict.fromkeys(OUTCOMES + ("objects", "extra"), 0) for s in names}
    scenes = []
    for seed in seeds:
        n = scene_objects(seed, lo, hi)
        frame, T, owner, objs = scene_view(seed, n, cell, cache, painted)
        row = {"seed": seed, "objects_placed": n}
        for s in names:
            r = score(fns[s](frame), owner)
            row[s] = {k: v for k, v in r.items() if k != "per_object"}
            row[s]["per_object"] = [[objs[k - 1], v] for k, v in sorted(r["per_object"].items())]
            for key in total[s]:
                total[s][key] += r[key]
        scenes.append(row)
        say(f"seed {seed} ({n} objects): " + "; ".join(
            f"{s} " + " ".join(f"{k}={row[s][k]}" for k in OUTCOMES + ("extra",)) for s in names))
    return {"seeds": seeds, "objects_range": [lo, hi], "one_colour": painted, "total": total, "scenes": scenes}


def table(result: dict) -> str:
    names = list(result["total"])
    lines = ["| outcome | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key in ("objects",) + OUTCOMES + ("extra",):
        cells = []
        for s in names:
            t = result["total"][s]
            share = f" ({100 * t[key] / t['objects']:.0f} %)" if key in OUTCOMES and t["objects"] else ""
            cells.append(f"{t[key]}{share}")
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _seeds(text: str) -> list[int]:
    from gripsense.errors import InputError
    try:
        if "-" in text:
            a, b = (int(v) for v in text.split("-", 1))
            return list(range(a, b + 1))
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--seeds {text!r}: give a range like 100-129 or a list like 1,2,3") from None


def main(argv=None) -> int:
    from gripsense.errors import InputError
    p = argparse.ArgumentParser(prog="python -m gripsense.clearing.segbench", description=__doc__.split("\n")[0])
    p.add_argument("--seeds", default="100-129")
    p.add_argument("--objects", nargs=2, type=int, default=(5, 8), metavar=("LO", "HI"))
    p.add_argument("--splitters", default="colour,shape")
    p.add_argument("--cache", help="folder keeping each scene's captured view")
    p.add_argument("--one-colour", action="store_true", help="every object painted one colour: shape alone separates them")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    try:
        names = a.splitters.split(",")
        unknown = [s for s in names if s not in splitters()]
        if unknown:
            raise InputError(f"--splitters {','.join(unknown)}: use colour and/or shape")
        result = run(_seeds(a.seeds), *a.objects, names, Path(a.cache) if a.cache else None,
                     a.one_colour, say=(lambda s: None) if a.json else print)
    except InputError as exc:
        print(f"segbench: {exc}")
        return 2
    print(json.dumps(result, indent=1) if a.json else table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
