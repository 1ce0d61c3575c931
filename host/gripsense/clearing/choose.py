"""Which object next, with which tool: every object segmented, highest and least obstructed first, the jaws only where their swept volume is free.

Rules (issue 16): the candidates are the depth segmenter's objects in the pick area, tried in
order of (failed attempts near it, fewest first; its top, highest first). For each, the tools in
the paper's order (`pipeline.perceive`: the cup where a flat face takes it, else the jaws); the
jaws only where both fingers, open, descending to the grasp and closing, sweep no point of the
scene cloud that is not the target's (`jaws_blocked`), and not where the pads would stop above
its middle (`pads_above_middle`: a pen); the cup only where a face allows it. An
option that failed before at the same place (within MEMORY_RADIUS_M) is not tried again: the
next try differs (the other tool, or another object first); after MAX_TRIES_PER_OBJECT failed
tries an object is left. When no object is free, the least obstructed jaw grasp is tried, and only
where it sweeps at most FORCED_MAX_POINTS of a neighbour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense import vacuum
from gripsense.grasp.dataset import MIN_POINTS
from gripsense.pipeline.gripper import jaw_opening_m
from gripsense.pipeline.perceive import CLOUD_VOXEL_M, MIN_MASK_PIXELS, Perception, perceive
from gripsense.perception.cloud_filter import clean_object_cloud
from gripsense.perception.depth_segment import DepthSegmentParams
from gripsense.perception.pointcloud import object_cloud, voxel_downsample

MODES = ("both", "jaw", "cup")            # the tools a run may use (the ablations: jaw only, cup only)
MEMORY_RADIUS_M = 0.03                    # a failure here counts for the object found here next time
# a colour part smaller than the depth segmenter's smallest object is no object (a paper cup's rim
# arc, 62 px, cut off its inside by the colour edge, was tried and the jaws closed on nothing; seed 1)
COLOUR_PART_MIN_PX = DepthSegmentParams().min_area_px
WIDTH_PERCENTILE = 0.5                    # `pads_above_middle`: a target's width across, as `grasp.fit` takes it
AREA_SLACK_M = 0.02                       # an object whose middle is this far outside the pick area is still a candidate
CHROMA_EDGE = 0.15                        # rg-chromaticity gradient (3x3 Sobel, 5 px blur: ~4x a step of 0.04)
CHROMA_DARK = 30.0                        # added to r + g + b: near-black pixels' chromaticity is noise
BLOCKING_POINTS = 5                       # this many scene points in a finger's sweep block the jaws (noise: fewer)
FINGER_THICKNESS_M = 0.010                # each finger with its pad, outside the opening (assumption, world.gripper)
YAW_STEPS_DEG = (0.0, 15.0, -15.0, 30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 75.0, -75.0, 90.0)
WIDTH_STEP_M = 0.005                      # free turns this close in width count as equally narrow
YAW_MEMORY_DEG = 20.0                     # a jaw grasp failed at this turn: try one at least this far from it
AREA_INSIDE_M = 0.003                     # a grasp slid into the pick area ends this far inside its edge
MAX_SLIDE_M = 0.04                        # assumption: a grasp is slid at most this far along the pads into the pick area
MIN_BAND_POINTS = 10                      # fewer target points between the pads: no grasp there (noise)
SLIDE_STEP_M = 0.005                      # slides this close count as equal when turns are ranked
# An object is tried at most this many times (attempts that moved the arm and failed, at its place):
# a retry differs from the try before (the other tool or a turn YAW_MEMORY_DEG away), but in the 10-
# scene benchmark of issue 16 a second try succeeded 2 times in 20 and a third or later 3 in 27
# (first tries 79 in 117): what failed once is mostly the object itself (a pen under the pads' edge,
# a prism's faces wedging out), and every further try is a likely failure and a push into neighbours.
MAX_TRIES_PER_OBJECT = 2
# When no object has a free jaw grasp, the least obstructed one is tried only where a finger sweeps
# at most this many neighbour points (2 mm voxels: about 1 cm^2, a finger brushing an edge). Over
# the run folders of issue 16's trial runs such a forced try succeeded 5 times in 8 at up to 25
# points, 2 in 7 at 26-100 and 1 in 7 beyond: a finger through a neighbour pushes it (a bottle was
# flung 1.4 m off the table), and the scene is better left with that object on it.
FORCED_MAX_POINTS = 25
NO_CUP = vacuum.VacuumParams(safety_factor=1e3)   # a threshold no face reaches: the jaws' grasp


LAST_SKIPPED: list[str] = []              # why the last `choose` that found nothing passed each over


@dataclass
class Candidate:
    """One object seen on the table: its mask, cloud, top and middle; `look` (`looks`) to know it
    again where it fell elsewhere."""

    label: int
    mask: np.ndarray
    cloud: np.ndarray
    top_z_m: float
    middle_xy: np.ndarray
    look: np.ndarray | None = None


# chromaticity r, g; long and short extent, top (m). The long extent is not compared: a pen half
# hidden by a neighbour, or split in two by it, read 2.2-8.0 cm long in one run (its short extent
# 1.0-1.1 cm, its top 1.1-1.2 cm, its colour within 0.01)
LOOK_TOLERANCE = np.array([0.04, 0.04, np.inf, 0.015, 0.02])
LOOK_RADIUS_M = 0.12         # ... within this of where it failed (a drop off the lift lands near; a twin further off is another)


def looks(rgb: np.ndarray, mask: np.ndarray, cloud: np.ndarray) -> np.ndarray:
    """What a camera knows an object by when it is not where it was: its mean rg chromaticity
    (shading-free, as `colour_split`), its extents along its outline's long and short axes (5-95th
    percentile of the cloud; `same_look` compares the short one) and its top. A pen dropped after a
    failed lift lands a few cm away and was tried 4 times, each time "a new object" at its new place."""
    chroma = np.full(2, np.nan)           # no colour seen: its look never matches another's
    if rgb is not None and int(np.count_nonzero(mask)):
        chroma = chromaticity(np.asarray(rgb, float)[mask]).mean(axis=0)
    long, short = outline_extents(cloud, 5.0)
    return np.array([*chroma, long, short, float(np.percentile(cloud[:, 2], 99.5))])


def outline_extents(cloud: np.ndarray, percentile: float) -> tuple[float, float]:
    """(long, short): a cloud's extents (m) along the principal axes of its points seen from above,
    from the `percentile`th to the (100 - `percentile`)th of its points along each."""
    xy = cloud[:, :2] - cloud[:, :2].mean(axis=0)
    axes = np.linalg.svd(xy, full_matrices=False)[2] if len(xy) >= 2 else np.eye(2)
    spread = [float(np.subtract(*np.percentile(xy @ a, [100 - percentile, percentile]))) for a in axes]
    return max(spread), min(spread)


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """rg chromaticity (r, g over r + g + b + CHROMA_DARK) of pixels (..., 3), in their own dtype."""
    return rgb[..., :2] / (rgb.sum(axis=-1, keepdims=True) + CHROMA_DARK)


def same_look(a, b) -> bool:
    return a is not None and b is not None and bool(np.all(np.abs(np.asarray(a) - np.asarray(b)) <= LOOK_TOLERANCE))


@dataclass
class Choice:
    candidate: Candidate
    perception: Perception
    tool: str
    turn_deg: float               # the jaw grasp turned this far about its approach axis from the network's
    skipped: list[str]            # why earlier candidates or options were passed over


def colour_split(rgb: np.ndarray, labels: np.ndarray, count: int) -> list[np.ndarray]:
    """The depth segmenter's objects, each split further where its colour changes. Touching
    objects at one height have no depth edge between them: the depth segmenter alone gives a pile
    as one object. The edges are taken on rg chromaticity (r, g over r + g + b), which shading
    (a factor on all three) leaves alone, so a box's lit top and shaded side stay one object."""
    import cv2
    c = np.asarray(rgb, np.float32)
    ab = chromaticity(c).astype(np.float32)
    ab = cv2.GaussianBlur(ab, (5, 5), 0)
    grad = sum(cv2.Sobel(ab[..., c], cv2.CV_32F, dx, 1 - dx, ksize=3) ** 2 for c in (0, 1) for dx in (0, 1))
    edge = np.sqrt(grad) > CHROMA_EDGE
    masks = []
    for k in range(1, count + 1):
        inside = labels == k
        n, cc = cv2.connectedComponents((inside & ~edge).astype(np.uint8), connectivity=4)
        parts = [cc == j for j in range(1, n)]
        parts = [m for m in parts if int(m.sum()) >= COLOUR_PART_MIN_PX]
        masks += parts if len(parts) > 1 else [inside]
    return masks


def colour_masks(frame, found=None) -> list[np.ndarray]:
    """The old segmentation (the baseline of `clearing.segbench`): depth objects split at colour edges
    only. `found`: `depth_instances(frame)`, when the caller has it."""
    from gripsense.perception.depth_segment import depth_instances
    found = depth_instances(frame) if found is None else found
    return colour_split(frame.color_rgb, found.labels, found.count)


def candidates(frame, T_base_camera, cell) -> list[Candidate]:
    """Every object in (or at the edge of) the pick area, each with its own cloud."""
    from gripsense.clearing.split import object_masks
    (x0, x1), (y0, y1) = cell.pick_area.x_m, cell.pick_area.y_m
    out = []
    for k, mask in enumerate(object_masks(frame), start=1):
        if int(mask.sum()) < MIN_MASK_PIXELS:
            continue
        # cleaned as `perceive` cleans its target's: flying pixels at depth edges would block a finger
        cloud = clean_object_cloud(voxel_downsample(object_cloud(frame, mask, T_base_camera), CLOUD_VOXEL_M)).points
        if len(cloud) < MIN_POINTS:
            continue                      # too few points to plan a grasp on (the planner refuses, ending the run)
        mid = np.median(cloud[:, :2], axis=0)
        if not (x0 - AREA_SLACK_M <= mid[0] <= x1 + AREA_SLACK_M and y0 - AREA_SLACK_M <= mid[1] <= y1 + AREA_SLACK_M):
            continue                      # the place area's objects, or one that left the table
        out.append(Candidate(k, mask, cloud, float(np.percentile(cloud[:, 2], 99.5)), mid,
                             looks(frame.color_rgb, mask, cloud)))
    return out


def jaws_blocked(grasp, closing_width_m: float, others: np.ndarray, jaw, opening_m: float | None = None) -> int:
    """How many points of `others` (base frame) lie in the fingers' sweep at `grasp` (TCP: z the
    approach, y the closing direction, x the pads' width): from the palm to the tips, across the
    pads' width, from the closed pad face out to the open finger's back, the jaws open to
    `opening_m` (None: the full opening)."""
    if len(others) == 0:
        return 0
    local = grasp.inverse().apply(others)
    x, y, z = np.abs(local[:, 0]), np.abs(local[:, 1]), local[:, 2]
    inner = max(closing_width_m / 2 - jaw.clearance_m, 0.0)
    outer = (jaw.opening_m if opening_m is None else opening_m) / 2 + FINGER_THICKNESS_M
    tip = jaw.pad_height_m / 2 + jaw.tip_below_pad_m
    inside = (x <= jaw.pad_width_m / 2 + jaw.clearance_m) & (y >= inner) & (y <= outer) & (z >= -jaw.palm_above_tcp_m) & (z <= tip)
    return int(inside.sum())


def _options(frame, T, cand: Candidate, mode: str, jaw) -> list[Perception]:
    """The grasps to try on `cand`, in the paper's order: the cup where a face takes it, then the jaws."""
    timings: dict = {}
    first = perceive(frame, T, timings, mask=cand.mask, jaw=jaw)
    opts = []
    if first.tool == "vacuum":
        if mode != "jaw":
            opts.append(first)
        if mode != "cup":
            second = perceive(frame, T, timings, mask=cand.mask, jaw=jaw, vacuum_params=NO_CUP)
            if second.tool == "parallel":
                opts.append(second)
    elif first.tool == "parallel" and mode != "cup":
        opts.append(first)
    return opts


def jaw_width_m(grasp, cloud: np.ndarray, jaw) -> float:
    """How wide the target is between the fingers at `grasp`: its points across the pads' width, from
    the tips up to the palm (the open fingers pass all of it coming down), across y. Only the pads'
    own band would see nothing of a box seen from above (its top lies above the pads), and a
    width of 0 fits any turn: the fingers then came down on a box longer than the opening."""
    return _band_width_m(_between_fingers(grasp, cloud, jaw))


def _band_width_m(band: np.ndarray) -> float:
    """Twice the farthest of `band`'s points (TCP frame) from the closing axis' centre; 0 for none."""
    return float(2 * np.max(np.abs(band[:, 1]))) if len(band) else 0.0


def _between_fingers(grasp, cloud: np.ndarray, jaw) -> np.ndarray:
    """The target's points (TCP frame) between the fingers at `grasp`: across the pads' width, from
    the tips up to the palm."""
    local = grasp.inverse().apply(cloud)
    tip = jaw.pad_height_m / 2 + jaw.tip_below_pad_m
    band = (np.abs(local[:, 0]) <= jaw.pad_width_m / 2) & (local[:, 2] <= tip) & (local[:, 2] >= -jaw.palm_above_tcp_m)
    return local[band]


def _turned(grasp, deg: float):
    from gripsense.arm.pose import Pose
    from scipy.spatial.transform import Rotation
    return Pose(grasp.position_m, grasp.rotation * Rotation.from_euler("z", deg, degrees=True))


@dataclass
class JawTry:
    """A jaw grasp turned `turn_deg` about its approach axis (and slid `slide_m` along the pads into
    the pick area): the target's width there, neighbour points swept."""

    grasp: object
    turn_deg: float
    width_m: float
    blocked: int
    slide_m: float = 0.0


def _centred(grasp, cloud: np.ndarray, jaw):
    """`grasp` moved along its closing axis to the middle of the target's points between the pads
    (after a slide the pads would otherwise meet the target off-centre: one finger on it); None when
    no point of the target is there."""
    from gripsense.arm.pose import Pose
    local = grasp.inverse().apply(cloud)
    band = (np.abs(local[:, 0]) <= jaw.pad_width_m / 2) & (np.abs(local[:, 2]) <= jaw.pad_height_m / 2)
    if int(band.sum()) < MIN_BAND_POINTS:
        return None
    shift = (local[band, 1].max() + local[band, 1].min()) / 2
    return Pose(grasp.position_m + shift * grasp.rotation.as_matrix()[:, 1], grasp.rotation)


def slid_inside(grasp, cloud: np.ndarray, pick_area, jaw):
    """A grasp outside the pick area (which the planner refuses) slid along the pads' width axis
    (along a long object, round a lying cup's body from its rim) by the least that brings it
    AREA_INSIDE_M inside, then centred on the target between the pads; (grasp, slide) or None when
    no slide along that axis gets it in or nothing of the target is there. A grasp inside is kept."""
    if _in_area(grasp.position_m, pick_area):
        return grasp, 0.0
    along = grasp.rotation.as_matrix()[:, 0]
    lo, hi = -np.inf, np.inf              # the slides s that put position + s * along inside, per axis
    for v, a, (b0, b1) in zip(grasp.position_m[:2], along[:2], (pick_area.x_m, pick_area.y_m)):
        b0, b1 = b0 + AREA_INSIDE_M, b1 - AREA_INSIDE_M
        if abs(a) < 1e-6:
            if not b0 <= v <= b1:
                return None
            continue
        s0, s1 = sorted(((b0 - v) / a, (b1 - v) / a))
        lo, hi = max(lo, s0), min(hi, s1)
    if lo > hi or min(abs(lo), abs(hi)) > MAX_SLIDE_M:
        return None
    s = lo if abs(lo) < abs(hi) else hi
    from gripsense.arm.pose import Pose
    moved = _centred(Pose(grasp.position_m + s * along, grasp.rotation), cloud, jaw)
    if moved is None or not _in_area(moved.position_m, pick_area):
        return None
    return moved, float(abs(s))


def jaw_tries(p: Perception, cand: Candidate, others: np.ndarray, jaw, failed_yaws: list[float],
              pick_area=None, narrow: bool = False) -> list[JawTry]:
    """The jaw grasp at each turn of YAW_STEPS_DEG (nearest the network's first) that the target fits
    and that did not fail here before, with how many neighbour points its fingers would sweep
    (open to the width and the clearance, `narrow`; else to the full opening). With
    `pick_area`, a turn whose grasp is outside it is slid inside (`slid_inside`) or dropped."""
    out = []
    for deg in YAW_STEPS_DEG:
        if any(abs((deg - f + 90.0) % 180.0 - 90.0) < YAW_MEMORY_DEG for f in failed_yaws):
            continue
        g, slide = _turned(p.grasp, deg), 0.0
        if pick_area is not None:
            inside = slid_inside(g, cand.cloud, pick_area, jaw)
            if inside is None:
                continue
            g, slide = inside
        # hardly anything of the target between the fingers, from the tips to the palm: they would
        # close on nothing (a 23-point rim arc's flying point put the TCP 5 cm over it, 3 tries; a
        # 22-point piece of a pen had 1 point there, the TCP 21 cm up; seed 1)
        band = _between_fingers(g, cand.cloud, jaw)
        if len(band) < MIN_BAND_POINTS:
            continue
        width = _band_width_m(band)
        if width + 2 * jaw.clearance_m <= jaw.opening_m:
            # the fingers sweep what the jaws really open to (`_execute`'s jaw_gap_m), not the full opening
            opening = jaw_opening_m(width, jaw) if narrow else None
            out.append(JawTry(g, deg, width, jaws_blocked(g, width, others, jaw, opening), slide))
    return out


def pads_above_middle(p: Perception, cand: Candidate, jaw) -> bool:
    """Do the pads stop above the target's middle height because the finger tips must stay off the
    table (`grasp.position`'s "tips_above_table")? The pads, 44 mm tall, reach no lower than 6 mm
    above the table; a pen lying there (8-15 mm across) meets them with its upper part only, and
    squeezed above its widest line it squirts out under them: in issue 16's trial runs every such
    jaw grasp of a pen failed (5 of 5, "never left the table"), each a push into its neighbours.
    The camera cannot tell a round section from a square one at 1 cm, so any object this low is
    left to the cup; the family's boxes and cubes are all 2 cm or more on their lowest side.

    Its height is its seen top, but no more than its width across (`outline_extents`, the
    planner's 0.5-99.5th percentiles): the realistic bench's hand-eye and depth-scale errors move
    the cloud's heights by up to 5 mm, not its widths. On seed 1 a 9.3 mm pen's top read 15 mm, and
    its jaw grasps were let through. Lone pens on the clearing table (realistic profile, 4 yaws
    each) read 1 mm narrower than they are, and this rule passes over every pen the jaws never
    held (8 and 10 mm across: 0 of 8 placed; 12 mm: 1 of 4) and tries every 14 mm pen (3 of 4)."""
    if "tips_above_table" not in p.grasp_info.get("adjustments", ()):
        return False
    down = max(-float(p.grasp.axis(2)[2]), 0.0)          # how much of the approach points down
    pads_low_z = float(p.grasp.position_m[2]) - down * jaw.pad_height_m / 2
    height = min(cand.top_z_m, outline_extents(cand.cloud, WIDTH_PERCENTILE)[1])
    return pads_low_z > height / 2


def _with_grasp(p: Perception, grasp, deg: float, width: float) -> Perception:
    from dataclasses import replace
    info = dict(p.grasp_info, position_m=grasp.position_m.tolist(), quaternion_wxyz=grasp.quaternion_wxyz().tolist(),
                closing_width_m=round(width, 5), clearing_turn_deg=deg)
    return replace(p, grasp=grasp, grasp_info=info)


def _in_area(position_m, pick_area) -> bool:
    (x0, x1), (y0, y1) = pick_area.x_m, pick_area.y_m
    return x0 <= position_m[0] <= x1 and y0 <= position_m[1] <= y1


def choose(frame, T_base_camera, cands: list[Candidate], failures: list[tuple],
           mode: str, jaw, pick_area, exclude: list = (), narrow: bool = False) -> Choice | None:
    """The next object and grasp (see the module docstring); None when nothing can be tried.

    `failures`: (middle_xy, tool, turn_deg, moved, look) of every failed attempt so far (`moved`
    False: a grasp the planner refused, which counts for the memory but not as one of the object's
    MAX_TRIES_PER_OBJECT tries, which count failures at its place or of its look, `same_look`); `exclude`: middles of objects not to try at all (no room for them
    in the place area); `narrow`: the jaws open only to the target's width and the clearance
    (`loop.jaw_gap_m`), else fully."""
    def within(xy, c: Candidate, radius_m: float = MEMORY_RADIUS_M) -> bool:
        return bool(np.hypot(*(np.asarray(xy) - c.middle_xy)) < radius_m)

    def near(c: Candidate) -> list[tuple]:
        return [f for f in failures if within(f[0], c)]

    def failed_near(c: Candidate) -> list[tuple[str, float]]:
        return [(f[1], f[2]) for f in near(c)]

    skipped = []
    least: tuple | None = None            # nothing free anywhere: the least obstructed jaw grasp
    for cand in sorted(cands, key=lambda c: (len(failed_near(c)), -c.top_z_m)):
        tried = failed_near(cand)
        where = f"object at ({cand.middle_xy[0]:.3f}, {cand.middle_xy[1]:.3f})"
        if any(within(xy, cand) for xy in exclude):
            skipped.append(f"{where}: no room for it in the place area")
            continue
        tries = sum(1 for f in failures
                    if f[3] and (within(f[0], cand) or (same_look(f[4], cand.look) and within(f[0], cand, LOOK_RADIUS_M))))
        if tries >= MAX_TRIES_PER_OBJECT:
            skipped.append(f"{where}: failed {tries} times (here, or nearby with its look), left where it lies")
            continue
        rest = [c.cloud for c in cands if c is not cand]
        others = np.vstack(rest) if rest else np.zeros((0, 3))
        options = _options(frame, T_base_camera, cand, mode, jaw)
        if not options:
            skipped.append(f"{where}: no tool takes it ({mode})")
        for p in options:
            if p.tool == "vacuum":
                if not _in_area(p.grasp.position_m, pick_area):
                    skipped.append(f"{where}: its cup grasp is outside the pick area (the planner grasps inside only)")
                    continue
                if any(t == "vacuum" for t, _ in tried):
                    skipped.append(f"{where}: the cup failed there before")
                    continue
                return Choice(cand, p, p.tool, 0.0, skipped)
            if pads_above_middle(p, cand, jaw):
                skipped.append(f"{where}: the pads would stop above its middle (the finger tips stay off the table): "
                               "too low for the jaws")
                continue
            tries = jaw_tries(p, cand, others, jaw, [d for t, d in tried if t == "parallel"], pick_area, narrow)
            # of the free turns the least slid into the pick area, then the narrowest (the jaws across
            # a box's faces, not its corners), then the nearest
            free = sorted((t for t in tries if t.blocked < BLOCKING_POINTS),
                          key=lambda t: (round(t.slide_m / SLIDE_STEP_M), round(t.width_m / WIDTH_STEP_M),
                                         abs(t.turn_deg)))
            if free:
                t = free[0]
                return Choice(cand, _with_grasp(p, t.grasp, t.turn_deg, t.width_m), p.tool, t.turn_deg, skipped)
            if not tries:
                skipped.append(f"{where}: " + ("the jaws failed here before at every turn that fits" if tried
                                               else "too wide for the jaws, outside the pick area, or not between "
                                                    "the fingers, at every turn"))
                continue
            best = min(tries, key=lambda t: t.blocked)
            skipped.append(f"{where}: a finger would sweep a neighbour at every turn ({best.blocked} points at least)")
            if least is None or best.blocked < least[2].blocked:
                least = (cand, p, best)
    if least is not None and least[2].blocked > FORCED_MAX_POINTS:
        skipped.append(f"nothing is free: the least obstructed jaw grasp sweeps {least[2].blocked} points of a "
                       f"neighbour (more than {FORCED_MAX_POINTS}), not tried")
    elif least is not None:
        cand, p, t = least
        skipped.append(f"nothing is free: trying the least obstructed, {t.blocked} points in a finger's sweep")
        return Choice(cand, _with_grasp(p, t.grasp, t.turn_deg, t.width_m), p.tool, t.turn_deg, skipped)
    LAST_SKIPPED[:] = skipped
    return None
