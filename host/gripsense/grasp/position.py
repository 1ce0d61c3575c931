"""Where the TCP goes once the orientation is known: the grasp position rule, and the tilt to a leaning top.

The network predicts the orientation (as in the paper); the position follows the annotation
rule, measured on the cloud: centred, along the closing axis (TCP y), between the extremes of the
object's top as the gripper meets it first and, along the pads' width (TCP x), under the top's
centroid, and along the approach `min(GRASP_DEPTH_M, half
the object's depth)` past that top, the depth being the larger of what the cloud shows along the
approach and the top's height above the table (base z = 0, as everywhere in gripsense): a
camera above a tall block sees only its top face. Under a narrow top (a bottle's cap, neck and
shoulder cone) the TCP goes deeper, until the pads' upper edge is below where the width across
the closing axis stops growing (`body_depth`): pads on a cone slide up it when the arm lifts.
It goes no deeper than the palm allows (`JawGeometry.max_depth_m`) nor below the object's middle,
nor so deep that the finger tips come within `JawGeometry.tip_clearance_m` of the table.
Across a round section (a can or bottle lying) it goes down to the section's centre
(`round_section_depth`): pads above the widest line meet the surface at an angle and slide up it.
Over a top wider than the body below it (a paper cup's rim and rolled lip over its tapered wall)
it goes up instead, until the fingers above the pads clear it (`finger_clear_depth`): the finger
face stands the pad's thickness behind the pad's, so a rim more than that wider than what the pads
meet stops the finger on the rim while the pads, and their sensors, are still off the wall. An
open container seen from above (`perception.containers.looks_like_open_container`) is gripped at
its rim too: a camera over it sees the rim and the inside, not the outer wall under the rim, and
the inner wall's profile reads the cup's 1.8 mm of taper over the pads' first 13 mm as about 1 mm
(the percentile's noise). On the clearing benchmark's seed 1 tables 11 of the paper cup's 23
failed jaw grasps crushed it; in the two diagnosed (scenes 0 and 32) the pads stood 35 mm under
the rim, the finger met the lip first and the board closed to its limit with no contact sensed.

The top is the band of points within TOP_BAND_M of the first surface along the approach: the top
face, a ball's cap, a cup's rim. For a box leaning on an edge it is instead the whole leaning face
(`top_face`, a plane fitted to the highest part of the cloud), whose centre is the body's centre:
a level band would take only the face's high edge, up to 4 cm off. The whole cloud's extremes would lean towards the camera, which sees one side of a
round object. Every height and extent is a percentile, never a single point.

`align_to_top` turns a top-down grasp onto a leaning top: a flat face that holds most of the top
region, spans 2.5 cm both ways and is tilted between MIN_TILT_RAD and MAX_TILT_RAD (a box
resting on an edge, not a ball's cap or a pen): the approach along the face's inward normal, the
closing axis kept as close to the predicted one as the face allows, so the pads close square on
the body's sides instead of 15° across them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripsense.grasp.annotate import GRASP_DEPTH_M
from gripsense.grasp.fit import JawGeometry
from gripsense.grasp.rotations import from_rotation, to_rotation

_LOW, _HIGH = 2.0, 98.0          # percentiles for extremes: stray depth points stay out
_TOP_PERCENTILE = 0.5            # the first surface along the approach (of 100)
TOP_BAND_M = 0.006               # points this close to the top plane are the top
TOP_REGION_M = 0.03              # the top plane is fitted to the points this close to the first surface
TOP_PLANE_TOLERANCE_M = 0.003    # RANSAC threshold of the top plane: 3 sigma of the noise at 0.45 m
MIN_TOP_SHARE = 0.3              # the plane must hold this share of the top region to be "the top"
MIN_TILT_RAD = math.radians(8)   # flatter tops are treated as level (2 mm noise tilts a 3 cm top by up to 7°)
MAX_TILT_RAD = math.radians(25)  # steeper ones are sides, not tops to grip under
TILT_MIN_SHARE = 0.6             # a top leans only when its plane holds most of the top region ...
TILT_MIN_EXTENT_M = 0.025        # ... and spans this much both ways: a pen's or a ball's cap does not
_MIN_BAND_POINTS = 16
PAD_HALF_WIDTH_M = 0.015         # pads 30 mm wide (emulator.physics)
OUTLINE_M = 0.0015               # a top's outline: its points this close to the hull's boundary
ROUND_TOLERANCE_M = 0.0015       # outline points this close to the fitted circle are on it (1-2 sigma
                                 # of the noise across a rim seen from above)
ROUND_MIN_SHARE = 0.7            # of the outline on the circle, and ...
ROUND_MIN_ARC_RAD = math.radians(200)   # ... the arc it covers, for a top to count as round
ROUND_MIN_RADIUS_M = 0.005
ROUND_SECTION_MIN_ARC_RAD = math.radians(120)   # a round section across the jaws: the arc seen of it
ROUND_SECTION_WIDTH_TOL = 0.15                  # its diameter against the width across the jaws
# The shoulder rule (`body_depth`): the pads go down past a narrow top (a bottle's cap, neck and
# shoulder cone) to where the object's width across the closing axis stops growing.
PROFILE_STEP_M = 0.002           # the width profile is sampled every 2 mm along the approach
NECK_PROBE_M = 0.02              # the top's width: of the points within 2 cm of the first surface ...
NECK_MAX_RATIO = 0.6             # ... at most this share of the body's half-width makes it a neck (a bottle's
                                 # cap is 0.4-0.5 of its body; a ball's cap 2 cm down is 0.8-1.0, an
                                 # inverted paper cup's 0.75, a lying cylinder's 0.9)
BODY_WIDTH_TOLERANCE = 0.05      # the body starts where the half-width is within 5 % (at least 1.5 mm)
BODY_MIN_TOLERANCE_M = 0.0015    # of its full one: 2-3 sigma of a percentile extent on a noisy cloud
FINGER_MARGIN_M = 0.0005         # the finger clears the top by the pad's setback less this (the profile's
                                 # percentile noise; a box's straight sides differ by well under it)
MIN_PAD_OVERLAP_M = 0.002        # the pads' lower edge at least this far below a low object's top
RIM_OVER_M = 0.003               # under a rim, the pads' upper edge this far above the first surface: a
                                 # rim is gripped on its lip, which must stay on the pads under the
                                 # bench's height error (hand-eye 1-3 mm); a lip 1 mm above the pads
                                 # rests on a finger, which carries the grip unsensed (measured on the
                                 # MuJoCo world: 5.5 N on a 4 N cup)
SHOULDER_MARGIN_M = 0.010        # the pads' upper edge this far below where the profile finds the body:
                                 # the tolerance leaves the cone's last ~4 mm uncounted (1.5 mm of a
                                 # 17 mm radius step over a 4 cm shoulder), the profile's 2 mm step, and
                                 # 4 mm to spare on the body


@dataclass
class TopFace:
    """The plane through the highest part of the cloud and the points near it (base frame)."""

    normal: np.ndarray     # unit, pointing up out of the object
    offset: float          # normal . p + offset = 0 on the plane
    band: np.ndarray       # (K, 3) points within TOP_BAND_M of the plane
    share: float           # of the top region's points the plane holds

    @property
    def tilt_rad(self) -> float:
        return float(math.acos(min(1.0, abs(self.normal[2]))))

    @property
    def leaning(self) -> bool:
        """A flat top of some size, tilted enough to grip along its normal (a box on an edge)."""
        if not (MIN_TILT_RAD <= self.tilt_rad <= MAX_TILT_RAD and self.share >= TILT_MIN_SHARE):
            return False
        centred = self.band - self.band.mean(axis=0)
        in_plane = centred - np.outer(centred @ self.normal, self.normal)
        _, s, vt = np.linalg.svd(in_plane, full_matrices=False)
        extents = [np.percentile(in_plane @ v, 98) - np.percentile(in_plane @ v, 2) for v in vt[:2]]
        return min(extents) >= TILT_MIN_EXTENT_M


def top_face(points_base: np.ndarray, approach: np.ndarray = np.array([0.0, 0.0, -1.0])) -> TopFace | None:
    """The top face as the gripper coming along `approach` meets it, or None when the top is no plane."""
    from gripsense.perception.geometry import ransac_plane

    cloud = np.asarray(points_base, dtype=float)
    along = cloud @ approach
    first = np.percentile(along, _TOP_PERCENTILE)
    region = cloud[along <= first + TOP_REGION_M]
    if len(region) < _MIN_BAND_POINTS:
        return None
    plane = ransac_plane(region, TOP_PLANE_TOLERANCE_M, rng=0, confidence=0.999)
    if plane is None or len(plane.inliers) < MIN_TOP_SHARE * len(region):
        return None
    normal, offset = plane.normal, plane.offset
    if normal @ approach > 0:
        normal, offset = -normal, -offset
    band = cloud[np.abs(cloud @ normal + offset) <= TOP_BAND_M]
    return TopFace(normal, float(offset), band, len(plane.inliers) / len(region))


def grasp_position(points_base: np.ndarray, q_wxyz: np.ndarray, top: TopFace | None = None,
                   jaw: JawGeometry = JawGeometry()) -> np.ndarray:
    """TCP position (m, base frame) for the grasp orientation q on the cloud."""
    return grasp_position_detail(points_base, q_wxyz, top, jaw)[0]


def grasp_position_detail(points_base: np.ndarray, q_wxyz: np.ndarray, top: TopFace | None = None,
                          jaw: JawGeometry = JawGeometry()) -> tuple[np.ndarray, tuple[str, ...]]:
    """(TCP position (m, base frame), adjustments): the grasp position for orientation q, and the
    rules that moved it: "below_shoulder" (`body_depth`, down past a narrow top), "under_rim"
    (`finger_clear_depth`, up so that the fingers clear a top wider than the body),
    "tips_above_table" (up so that the finger tips stay off the table), "at_equator" (down to
    the centre of a round section across the jaws, `round_section_depth`)."""
    cloud = np.asarray(points_base, dtype=float)
    axes = to_rotation(q_wxyz).as_matrix()          # columns: TCP x, y, z in the base frame
    local = cloud @ axes                            # coordinates along TCP x, y, z
    low = np.percentile(local, _LOW, axis=0)
    high = np.percentile(local, _HIGH, axis=0)
    first_surface = float(np.percentile(local[:, 2], _TOP_PERCENTILE))
    if top is None:
        top = top_face(cloud, axes[:, 2])
    if top is not None and top.leaning and len(top.band) >= _MIN_BAND_POINTS:
        band = top.band @ axes
    else:
        band = local[local[:, 2] <= first_surface + TOP_BAND_M]
    along_pads = 0.5 * (low[0] + high[0])
    round_centre = _round_centre(band[:, :2]) if len(band) >= _MIN_BAND_POINTS else None
    if round_centre is not None:
        # A round top (a cup's rim, a bottle's cap, a ball's cap): the centre of the circle its
        # outline lies on, which a missing arc (the stereo shadow, the near rim edge-on) does not move.
        along_pads = float(round_centre[0])
        low[1] = high[1] = float(round_centre[1])
    elif len(band) >= _MIN_BAND_POINTS:
        low[:2] = np.percentile(band[:, :2], _LOW, axis=0)
        high[:2] = np.percentile(band[:, :2], _HIGH, axis=0)
        # Along the pads' width the grasp goes under the top's centroid (a body gripped beside its
        # centroid tips between the pads: an L shape's is not at its extremes' midpoint); along the
        # closing axis the closing jaws centre the body themselves, between its extremes.
        inside = np.all((band[:, :2] >= low[:2]) & (band[:, :2] <= high[:2]), axis=1)
        along_pads = float(band[inside, 0].mean()) if inside.any() else 0.5 * (low[0] + high[0])
        # Along the closing axis, the extremes of what lies between the pads (their 30 mm strip).
        strip = band[np.abs(band[:, 0] - along_pads) <= PAD_HALF_WIDTH_M]
        if len(strip) >= _MIN_BAND_POINTS:
            low[1], high[1] = np.percentile(strip[:, 1], [_LOW, _HIGH])
    top_height = max(0.0, float(np.percentile(cloud[:, 2], 100 - _TOP_PERCENTILE)))
    # The TCP no lower than the object's middle (its pads' centre in the upper half, as the
    # annotation rule has it; a short object's pads stop where they did).
    half_depth = 0.5 * max(high[2] - first_surface, top_height)
    depth = min(GRASP_DEPTH_M, half_depth)
    adjustments = []
    deepest = min(half_depth, jaw.max_depth_m)
    centre_xy = (along_pads, 0.5 * (low[1] + high[1]))
    if deepest > depth:
        body = body_depth(local, first_surface, centre_xy, deepest)
        if body is not None:
            wanted = min(body + 0.5 * jaw.pad_height_m + SHOULDER_MARGIN_M, deepest)
            if wanted > depth + 0.001:
                depth = wanted
                adjustments.append("below_shoulder")
    equator = round_section_depth(local, first_surface, centre_xy)
    if equator is not None and depth + 0.002 < min(equator, deepest):
        # a round section across the jaws (a can or bottle lying): pads on its widest line, not
        # above it, where they meet the surface at an angle and slide up it on the lift (no
        # lower than the middle, which the centre's fit may overshoot by the noise)
        depth = min(equator, deepest)
        adjustments.append("at_equator")
    clear = finger_clear_depth(local, first_surface, centre_xy, depth, jaw, open_top=_open_from_above(cloud, axes))
    if clear < depth - 0.001:
        depth = clear
        adjustments.append("under_rim")
    # The finger tips above the table (base z = 0): on a low object (a pen lying, a small cube)
    # the rule's depth would put them into it, and the jaws jam on the table before they close.
    down = -float(axes[2, 2])                       # how much of the approach points down
    if down > 1e-6:
        z_first = float((axes @ np.array([along_pads, centre_xy[1], first_surface]))[2])
        tips_ok = (z_first - jaw.tip_clearance_m) / down - jaw.tip_below_tcp_m
        if tips_ok < depth - 0.0005:
            # the TCP may stand above the object's top (a pen: the pads' lower 4 mm on it), but
            # the pads keep MIN_PAD_OVERLAP_M on the object, or there is nothing to grip
            depth = max(tips_ok, MIN_PAD_OVERLAP_M - 0.5 * jaw.pad_height_m)
            adjustments.append("tips_above_table")
    centre_local = np.array([along_pads, centre_xy[1], first_surface + depth])
    return axes @ centre_local, tuple(adjustments)


def _profile_points(local: np.ndarray, first_surface: float, centre_xy: tuple[float, float]):
    """(depth below the first surface, distance across the closing axis from the grasp's centre)
    of the points within the pads' 30 mm strip, or of every point when the strip holds too few:
    what the width profiles (`body_depth`, `finger_clear_depth`) are made of."""
    below = local[:, 2] - first_surface
    strip = np.abs(local[:, 0] - centre_xy[0]) <= PAD_HALF_WIDTH_M
    use = strip if strip.sum() >= 4 * _MIN_BAND_POINTS else np.ones(len(local), dtype=bool)
    return below[use], np.abs(local[use, 1] - centre_xy[1])


def round_section_depth(local: np.ndarray, first_surface: float, centre_xy: tuple[float, float]) -> float | None:
    """How far below the first surface the centre of a round section across the closing axis
    lies (m), or None when the section is not round.

    The points within the pads' strip, in the plane of the closing axis and the approach (TCP y,
    z), get a circle (Kasa's least squares, once more without the points off it by more than
    ROUND_TOLERANCE_M); the section is round when ROUND_MIN_SHARE of them lie on it, they cover
    ROUND_SECTION_MIN_ARC_RAD of it (the camera sees the upper part of a lying can), and its
    diameter is the section's extent across the jaws within ROUND_SECTION_WIDTH_TOL. A box's or
    an upright cylinder's section is a rectangle and fits no such circle."""
    strip = np.abs(local[:, 0] - centre_xy[0]) <= PAD_HALF_WIDTH_M
    if strip.sum() < 4 * _MIN_BAND_POINTS:
        return None
    yz = local[strip][:, 1:3]
    width_m = float(np.percentile(yz[:, 0], _HIGH) - np.percentile(yz[:, 0], _LOW))
    fit = _circle_fit(yz, 4 * _MIN_BAND_POINTS)
    if fit is None:
        return None
    cy, cz, r, use = fit
    if use.mean() < ROUND_MIN_SHARE or abs(2 * r - width_m) > ROUND_SECTION_WIDTH_TOL * width_m:
        return None
    if _arc_covered(yz[use], cy, cz) < ROUND_SECTION_MIN_ARC_RAD:
        return None
    return float(cz - first_surface)


def _open_from_above(cloud: np.ndarray, axes: np.ndarray) -> bool:
    """Whether the jaws come down (within MAX_TILT_RAD of vertical) over an open container's rim."""
    from gripsense.perception.containers import looks_like_open_container

    return -float(axes[2, 2]) >= math.cos(MAX_TILT_RAD) and looks_like_open_container(cloud)


def finger_clear_depth(local: np.ndarray, first_surface: float, centre_xy: tuple[float, float], depth: float,
                       jaw: JawGeometry, open_top: bool = False) -> float:
    """The TCP depth (m below the first surface, at most `depth`) at which the fingers above the
    pads clear the object's top: `depth` itself unless the top (the points within TOP_BAND_M of
    the first surface) is wider across the closing axis than what the pads meet below it, by more
    than the pads' setback (`JawGeometry.pad_setback_m` less FINGER_MARGIN_M); then half the pad's
    height less RIM_OVER_M, the pads' upper edge just above the first surface, so they meet the
    rim and nothing is above them. Half-widths about the grasp's centre within the pads' strip, as
    in `body_depth`. Two zones rather than a search along the depth: the top band's own noise
    would otherwise count as body just under it. `open_top`: the cloud is an open container seen
    from above, whose points under the top are its inside: its rim is gripped (the container test
    has found the rim; within the pads' strip the rim may be mostly hidden by a neighbour)."""
    half_pad = 0.5 * jaw.pad_height_m
    if depth <= half_pad - RIM_OVER_M:
        return depth
    if open_top:
        return half_pad - RIM_OVER_M
    below, off_centre = _profile_points(local, first_surface, centre_xy)
    top = below <= TOP_BAND_M
    under = (below > TOP_BAND_M) & (below <= depth + half_pad)
    if top.sum() < _MIN_BAND_POINTS or under.sum() < _MIN_BAND_POINTS:
        return depth            # the cloud cannot say (a box's unseen sides): as before
    flare = np.percentile(off_centre[top], _HIGH) - np.percentile(off_centre[under], _HIGH)
    return half_pad - RIM_OVER_M if flare > jaw.pad_setback_m - FINGER_MARGIN_M else depth


def body_depth(local: np.ndarray, first_surface: float, centre_xy: tuple[float, float], deepest: float) -> float | None:
    """How far below the first surface (m, along the approach) the body starts under a narrow top,
    or None when the top is no neck.

    `local`: the cloud in TCP coordinates (x along the pads' width, y the closing axis, z the
    approach); `centre_xy`: the grasp's centre across the approach (the top's centre). The
    profile is the half-width across the closing axis about that centre (98th percentile of
    |y - centre|, within the pads' 30 mm strip when it holds enough points) of every point
    between the first surface and a depth, sampled every PROFILE_STEP_M down to `deepest`. It is
    cumulative, so it grows while a cap, neck or shoulder cone widens and stops at the body: a
    body wall the camera sees edge-on below the shoulder, or not at all, does not narrow it; and
    it is a half-width about the centre because a tilted camera sees a steep shoulder on its near
    side only (a full width would read 45 of a 64 mm body). The top is a neck when its half-width
    (of the points within NECK_PROBE_M) is at most NECK_MAX_RATIO of the full one; the body starts
    at the first depth within BODY_WIDTH_TOLERANCE (at least BODY_MIN_TOLERANCE_M) of the full.
    """
    below, off_centre = _profile_points(local, first_surface, centre_xy)
    if (below <= NECK_PROBE_M).sum() < _MIN_BAND_POINTS or (below <= deepest).sum() < 4 * _MIN_BAND_POINTS:
        return None

    def half_width(depth: float) -> float:
        return float(np.percentile(off_centre[below <= depth], _HIGH))

    full = half_width(deepest)
    if half_width(NECK_PROBE_M) > NECK_MAX_RATIO * full:
        return None
    tolerance = max(BODY_MIN_TOLERANCE_M, BODY_WIDTH_TOLERANCE * full)
    for depth in np.arange(NECK_PROBE_M, deepest + 1e-9, PROFILE_STEP_M):
        if half_width(float(depth)) >= full - tolerance:
            return float(depth)
    return float(deepest)


def _round_centre(xy: np.ndarray) -> np.ndarray | None:
    """The centre of the circle the outline of a round top lies on, or None when the top is not round.

    The outline is the band's points within OUTLINE_M of its convex hull's boundary; a circle is
    fitted to them (Kasa's linear least squares), once more without the points more than
    ROUND_TOLERANCE_M off it (a chord the hull draws across a missing arc), and accepted when at
    least ROUND_MIN_SHARE of the outline lies within tolerance and covers ROUND_MIN_ARC_RAD of it.
    A rectangle's outline runs along straight sides and is not accepted.
    """
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(xy)
    except QhullError:
        return None
    inside = -(xy @ hull.equations[:, :2].T + hull.equations[:, 2]).max(axis=1)   # distance to the nearest edge
    outline = xy[inside <= OUTLINE_M]
    if len(outline) < _MIN_BAND_POINTS:
        return None
    fit = _circle_fit(outline, _MIN_BAND_POINTS)
    if fit is None:
        return None
    cx, cy, r, use = fit
    if use.mean() < ROUND_MIN_SHARE or r < ROUND_MIN_RADIUS_M:
        return None
    if _arc_covered(outline[use], cx, cy) < ROUND_MIN_ARC_RAD:
        return None
    return np.array([cx, cy])


def _circle_fit(pts: np.ndarray, min_points: int):
    """(cx, cy, r, on_circle) of the circle through 2-D `pts` (Kasa's linear least squares, once
    more without the points more than ROUND_TOLERANCE_M off it), or None when fewer than
    `min_points` stay on it."""
    use = np.ones(len(pts), dtype=bool)
    for _ in range(2):
        A = np.c_[2 * pts[use], np.ones(use.sum())]
        b = (pts[use] ** 2).sum(axis=1)
        (cx, cy, c), *_ = np.linalg.lstsq(A, b, rcond=None)
        r = float(np.sqrt(max(c + cx * cx + cy * cy, 0.0)))
        use = np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r) <= ROUND_TOLERANCE_M
        if use.sum() < min_points:
            return None
    return float(cx), float(cy), r, use


def _arc_covered(pts: np.ndarray, cx: float, cy: float) -> float:
    """The arc (rad) of the circle about (cx, cy) that `pts` cover: 2 pi less the largest gap."""
    angles = np.sort(np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx))
    return float(2 * np.pi - np.diff(np.r_[angles, angles[0] + 2 * np.pi]).max())


def align_to_top(q_wxyz: np.ndarray, top: TopFace | None) -> tuple[np.ndarray, bool]:
    """(q, turned): q turned so that it approaches along the tilted top's inward normal, when the
    top leans (`TopFace.leaning`) and q does not already approach so."""
    if top is None or not top.leaning:
        return np.asarray(q_wxyz, dtype=float), False
    R = to_rotation(q_wxyz).as_matrix()
    approach = -top.normal
    if R[:, 2] @ approach > math.cos(MIN_TILT_RAD):
        return np.asarray(q_wxyz, dtype=float), False
    closing = R[:, 1] - (R[:, 1] @ approach) * approach   # the predicted closing axis, in the face
    if np.linalg.norm(closing) < 1e-6:
        return np.asarray(q_wxyz, dtype=float), False
    closing /= np.linalg.norm(closing)
    x = np.cross(closing, approach)
    from scipy.spatial.transform import Rotation
    return from_rotation(Rotation.from_matrix(np.stack([x, closing, approach], axis=1))), True
