"""Touching objects of one colour and one height, split by their outline's shape (issue 16).

The depth segmenter cuts at depth edges and creases, `choose.colour_split` at colour edges; paper
cups standing rim to rim have neither between them, and read as one object too wide for the
jaws. Seen from above, though, touching objects meet at a neck: the outline of two discs side
by side narrows where they touch. Each segment's outline (`_core`: its pixels above FLOOR_SHARE
of its top, holes filled, so a cup is a disc, not a ring, and the table the segmenter took
between cups drops out) is cut where it has a neck (`_bodies`): raising a level through its
distance transform (each pixel's distance to the outline), the parts above the level fall apart
at a neck narrower than twice the level; each part whose widest inscribed disc is at least
1 / NECK_RATIO times wider than the neck is a body, and the bodies are grown back down the
distance transform level by level (a watershed), so the cut runs through the neck. A cut is
kept only where every piece is nearly convex (MIN_SOLIDITY): a partly hidden object (a crescent
round a ball in front of it) has a neck of its own, a whole object seen from above does not.

A convex outline has no neck, so one object never splits, whatever its shading (a box's lit
and shaded faces), its length (a lying bottle), or its rim and inside; a bottle's neck is no
wider than its own inscribed disc, so it is no body and stays on the bottle. Whatever lies
outside the outline (floors, the table between cups, pixels without depth) goes to the nearest
piece.

What a neck cannot separate: objects whose outlines together stay nearly convex (two boxes of
one height face to face; a block lying on a box of its colour).
"""

from __future__ import annotations

import numpy as np

NECK_RATIO = 0.8          # a neck is at most this share of the narrower body's widest disc (three cups
                          # in a triangle, seen obliquely: 0.78; tuned on scenes 0-19 and four by hand)
MIN_PIECE_PX = 150        # a cut leaving a piece smaller than this (the depth segmenter's min_area_px) is no cut
MIN_PEAK_PX = 4.0         # a body reaches at least this far inside (px): thinner parts (a pen lying,
                          # 7 px across at 0.45 m) are never bodies of their own
FLOOR_SHARE = 0.25        # assumption: an object's outline is its pixels above this share of its top
                          # (a cup's floor, 1 cm up in a 9.5 cm cup, is not its outline)
MIN_SOLIDITY = 0.85       # assumption: each piece of a split is this convex (a disc, a box's top: 0.95-1)
LEVEL_STEP_PX = 1.0       # the levels of the distance transform tried, px apart


def object_masks(frame) -> list[np.ndarray]:
    """The clearing loop's objects: depth objects split at colour edges (`choose.colour_masks`),
    each then split at necks of its outline (`neck_split`)."""
    from gripsense.clearing.choose import colour_masks
    from gripsense.perception.depth_segment import depth_instances
    found = depth_instances(frame)
    out = []
    for mask in colour_masks(frame, found):
        out += neck_split(mask, found.heights)
    return out


def _core(mask: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """The outline of `mask` seen from above: its pixels above FLOOR_SHARE of its top, holes filled.
    Below that share lie what the depth segmenter gave it beside the object's own top (the table
    or a cup's lower outer wall in the notches between touching cups, seen obliquely), which hide
    the necks; the holes are a cup's inside (a ring has no neck where two rings cross) and the
    gap enclosed between three touching cups."""
    from scipy import ndimage
    h = np.where(mask, np.nan_to_num(heights, nan=0.0), 0.0)
    top = float(np.percentile(h[mask], 95))
    return ndimage.binary_fill_holes(mask & (h > FLOOR_SHARE * top))


def neck_split(mask: np.ndarray, heights: np.ndarray | None = None) -> list[np.ndarray]:
    """`mask` cut at the necks of its outline (see the module docstring); [mask] when it has none.
    With `heights` (above the table, m) the outline is its core's (`_core`), and what lies outside
    the core goes to the nearest piece."""
    from scipy import ndimage
    ys, xs = np.nonzero(mask)
    if len(ys) < 2 * MIN_PIECE_PX:
        return [mask]
    y0, y1, x0, x1 = max(ys.min() - 1, 0), ys.max() + 2, max(xs.min() - 1, 0), xs.max() + 2
    crop = mask[y0:y1, x0:x1]
    core = _core(crop, heights[y0:y1, x0:x1]) if heights is not None else crop
    pieces = _neck_pieces(core)
    if len(pieces) < 2:
        return [mask]
    # the rest of the mask (floors, enclosed table, no-depth pixels) to the nearest piece's pixel
    owner = np.zeros(crop.shape, np.int32)
    for i, piece in enumerate(pieces, start=1):
        owner[piece] = i
    _, (iy, ix) = ndimage.distance_transform_edt(owner == 0, return_indices=True)
    owner = np.where(crop, owner[iy, ix], 0)
    out = []
    for i in range(1, len(pieces) + 1):
        full = np.zeros_like(mask)
        full[y0:y1, x0:x1] = owner == i
        out.append(full)
    return out


def _neck_pieces(region: np.ndarray) -> list[np.ndarray]:
    """`region` (bool) cut at its necks: see `_bodies`."""
    import cv2
    dt = cv2.distanceTransform(region.astype(np.uint8), cv2.DIST_L2, 5)
    return _bodies(dt, region, MIN_PEAK_PX)


def _bodies(dt: np.ndarray, region: np.ndarray, level: float) -> list[np.ndarray]:
    """`region` cut at its necks, recursively. Raising a level through the distance transform `dt`
    (each pixel's distance to the outline), the region's pixels above it fall apart where a neck is
    narrower than twice the level; the parts are bodies when each reaches NECK_RATIO^-1 x the level
    (its widest disc is that much wider than the neck) and MIN_PEAK_PX. At the first level with two
    or more bodies, every pixel goes to the nearest body and each piece is cut again, higher up."""
    from scipy import ndimage
    top = float(dt[region].max(initial=0.0))
    while level < top:
        parts, n = ndimage.label(region & (dt > level))
        if n > 1:
            peak = ndimage.maximum(dt, parts, index=np.arange(1, n + 1))
            bodies = np.flatnonzero((peak * NECK_RATIO >= level) & (peak >= MIN_PEAK_PX)) + 1
            if len(bodies) > 1:
                pieces = _grown(np.where(np.isin(parts, bodies), parts, 0), dt, region, level, bodies)
                if all(int(p.sum()) >= MIN_PIECE_PX and _solidity(p) >= MIN_SOLIDITY for p in pieces):
                    return [q for p in pieces for q in _bodies(dt, p, level)]
        level += LEVEL_STEP_PX
    return [region]


def _grown(seeds: np.ndarray, dt: np.ndarray, region: np.ndarray, level: float, bodies) -> list[np.ndarray]:
    """The bodies grown back down the distance transform, level by level (a watershed by flooding):
    so the pieces meet at the necks, not halfway between the bodies' middles."""
    from scipy import ndimage
    lab = seeds.copy()
    for lo in list(np.arange(level - LEVEL_STEP_PX, 0.0, -LEVEL_STEP_PX)) + [-1.0]:
        allowed = region & (dt > lo)
        while True:
            near = ndimage.grey_dilation(lab, size=3)
            new = allowed & (lab == 0) & (near > 0)
            if not new.any():
                break
            lab[new] = near[new]
    if (region & (lab == 0)).any():      # parts of the region no body reaches: to the nearest
        _, (iy, ix) = ndimage.distance_transform_edt(lab == 0, return_indices=True)
        lab = np.where(region, lab[iy, ix], 0)
    return [lab == b for b in bodies]


def _solidity(piece: np.ndarray) -> float:
    """Area over its convex hull's area: a piece of an occluded object (a crescent round a ball in
    front of it) is far from convex, a whole object seen from above is not."""
    import cv2
    pts = cv2.findNonZero(piece.astype(np.uint8))
    hull = cv2.convexHull(pts)
    return float(piece.sum()) / max(cv2.contourArea(hull) + 0.5 * cv2.arcLength(hull, True), 1.0)
