"""The place area: objects set down side by side round the cell's place position(s), packed, never stacked.

The area is a CELL_M occupancy grid, HALF_SIZE_M round the cell's [place] position (and round each
of its `more_positions_m`, filled after it), less what lies outside the workspace, beyond REACH_M
or within MIN_REACH_M of the arm's base axis. An object is carried without turning where it fits
so (else turned about the vertical, `loop.PLACE_TURNS_DEG`), so where it will stand is its seen
outline (the cloud's x, y) moved by the grasp's move (and turned about the grasp: `turned_about`);
it is dilated by GAP_M.
The next slot is the grasp position nearest the area's corner by the arm's base and far from the
pick area (corner packing) whose outline lies on free cells only; `take` marks it as used once the
object is placed.
"""

from __future__ import annotations

import numpy as np

HALF_SIZE_M = (0.15, 0.12)    # the place area round the cell's [place] position: x 0.0-0.30, y 0.10-0.34 m
                              # on the clearing cell (x 0.10-0.40 on the example cell), beside the pick area
                              # (assumption: room for 8 objects)
CELL_M = 0.005
SLOT_STEP_M = 0.01
GAP_M = 0.01
KEEP_OFF_PICK_M = 0.03       # nothing is placed this close to the pick area (nor counted as placed there)
REACH_M = 0.42                # the Lite 6 reaches 440 mm from its base axis
MIN_REACH_M = 0.15            # nothing is placed nearer its base axis: the base (13 cm across) and the folded
                              # arm over it (assumption: 8 cm beyond the base's edge for the tool and fingers)
FINGER_MARGIN_M = 0.07        # the open fingers' reach beyond an object at the area's edge (5 cm + the finger)


class PlaceArea:
    """The place areas of a run: HALF_SIZE_M round the cell's [place] position, then round each of
    its `more_positions_m` (filled one after another), on one occupancy grid."""

    def __init__(self, cell):
        self.centres = [np.asarray(c, float)[:2] for c in (cell.place.position_m, *cell.place.more_positions_m)]
        # the grid reaches FINGER_MARGIN_M beyond the areas: the open fingers of an object set down
        # at an edge stand there, and must find nothing there either (`find_slot`'s clear_xy)
        half = np.asarray(HALF_SIZE_M) + FINGER_MARGIN_M
        self.origin = np.min(self.centres, axis=0) - half
        top = np.max(self.centres, axis=0) + half
        n = tuple(int(round(v)) + 1 for v in (top - self.origin) / CELL_M)
        xs = self.origin[0] + CELL_M * np.arange(n[0])
        ys = self.origin[1] + CELL_M * np.arange(n[1])
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        ws = cell.workspace
        self.pick = cell.pick_area
        inside = np.zeros(X.shape, bool)
        for c in self.centres:
            inside |= (np.abs(X - c[0]) <= HALF_SIZE_M[0] + 1e-9) & (np.abs(Y - c[1]) <= HALF_SIZE_M[1] + 1e-9)
        self.usable = (inside & (X >= ws.x_m[0]) & (X <= ws.x_m[1]) & (Y >= ws.y_m[0]) & (Y <= ws.y_m[1])
                       & (np.hypot(X, Y) <= REACH_M) & (np.hypot(X, Y) >= MIN_REACH_M)
                       & ~self._near_pick(X, Y, KEEP_OFF_PICK_M))
        self.used = np.zeros_like(self.usable)
        self.off_pick = ~self._near_pick(X, Y, 0.0)      # the fingers may stand anywhere but over the pick area
        step = np.arange(-HALF_SIZE_M[0], HALF_SIZE_M[0] + 1e-9, SLOT_STEP_M)
        pick_y = float(np.mean(self.pick.y_m))
        self.slots = np.zeros((0, 2))
        for c in self.centres:
            slots = np.array([(c[0] + a, c[1] + b) for a in step for b in step])
            # from the corner far from the pick area and near the arm's base: packing from a corner leaves
            # room for a large object (from the middle it does not), and the carry to each later slot,
            # nearer the pick area, never passes over an object already placed (a tall bottle is hit)
            far = np.array([c[0] - HALF_SIZE_M[0], c[1] + np.copysign(HALF_SIZE_M[1], c[1] - pick_y)])
            self.slots = np.vstack([self.slots, slots[np.argsort(np.abs(slots - far).sum(axis=1), kind="stable")]])
        self.placed = 0

    def _near_pick(self, x, y, margin_m: float):
        (x0, x1), (y0, y1) = self.pick.x_m, self.pick.y_m
        return (x >= x0 - margin_m) & (x <= x1 + margin_m) & (y >= y0 - margin_m) & (y <= y1 + margin_m)

    def contains(self, xy) -> bool:
        """A placed object's middle: inside a place area's rectangle, and not in the pick area's reach."""
        x, y = np.asarray(xy, float)[:2]
        return bool(any(np.all(np.abs(np.array([x, y]) - c) <= np.asarray(HALF_SIZE_M) + GAP_M) for c in self.centres)
                    and not self._near_pick(x, y, KEEP_OFF_PICK_M))

    def _ij(self, xy: np.ndarray) -> np.ndarray:
        """Grid indices of base-frame points (x, y)."""
        return np.round((np.asarray(xy, float)[:, :2] - self.origin) / CELL_M).astype(int)

    def _cells(self, outline_xy: np.ndarray, slot) -> tuple[np.ndarray, np.ndarray] | None:
        ij = self._ij(outline_xy + np.asarray(slot)[:2])
        if ij.min() < 0 or ij[:, 0].max() >= self.used.shape[0] or ij[:, 1].max() >= self.used.shape[1]:
            return None
        return ij[:, 0], ij[:, 1]

    def find_slot(self, outline_xy: np.ndarray, seen: np.ndarray | None = None,
                  clear_xy: np.ndarray | None = None, reachable=None) -> np.ndarray | None:
        """The first free grasp position (bottom-left) for an object of `outline_xy` (its outline
        relative to the grasp, dilated: `outline`); None when it fits nowhere. `seen`: base-frame
        points of whatever the camera sees standing on the table now (`seen_above_table`): their
        cells are not free either, placed by the run or not (an object pushed out of the pick area).
        `clear_xy` (relative to the grasp, `fingers_outline`): cells that must hold nothing, but may
        lie beyond the area's edge (not over the pick area). `reachable(slot)`: False where the arm
        cannot carry this object there (the slot is passed over, not refused later by the planner)."""
        used = self.used | self._standing(seen)
        for s in self.slots:
            cells = self._cells(outline_xy, s)
            if cells is None or not self.usable[cells].all() or used[cells].any():
                continue
            if clear_xy is not None:
                around = self._cells(clear_xy, s)
                if around is None or used[around].any() or not self.off_pick[around].all():
                    continue
            if reachable is not None and not reachable(s):
                continue
            return s
        return None

    def _standing(self, points: np.ndarray | None) -> np.ndarray:
        """Cells where the seen points show something standing: SEEN_MIN_POINTS or more cells of a
        cell's 3 x 3 neighbourhood hold a point. The D435i's depth noise at 0.5 m puts single points
        more than SEEN_ABOVE_TABLE_M up over the bare table (76 cells of the example's place area
        in one realistic capture, none of them an object), and each would have blocked every slot
        it falls in; an object's top or side fills its neighbourhood."""
        from scipy.ndimage import convolve
        grid = self._cells_of(points)
        return grid & (convolve(grid.astype(np.int32), np.ones((3, 3), np.int32), mode="constant") >= SEEN_MIN_POINTS)

    def _cells_of(self, points: np.ndarray | None) -> np.ndarray:
        grid = np.zeros_like(self.used)
        if points is None or len(points) == 0:
            return grid
        ij = self._ij(points)
        ok = np.all((ij >= 0) & (ij < grid.shape), axis=1)
        grid[ij[ok, 0], ij[ok, 1]] = True
        return grid

    def take(self, outline_xy: np.ndarray, slot, placed: bool = True) -> None:
        """The outline set down at `slot` fills its cells; `placed` False: an object lost over its slot
        (it lies there, but was not placed)."""
        cells = self._cells(outline_xy, slot)
        if cells is not None:
            self.used[cells] = True
            self.placed += int(placed)


SEEN_ABOVE_TABLE_M = 0.01     # a point this high above the table may be something standing there ...
SEEN_MIN_POINTS = 4           # ... where this many cells of its 3 x 3 neighbourhood hold such a point (`_standing`)


def seen_above_table(frame, T_base_camera) -> np.ndarray:
    """Base-frame points of everything the capture shows standing on the table (voxelled): more
    than SEEN_ABOVE_TABLE_M above the table's plane as this frame sees it (`depth_segment`'s RANSAC
    plane and heights), not above the base frame's z = 0. The realistic bench's hand-eye, depth-scale
    and table-height errors tilt and lift the bare table in the base frame by up to about 1 cm at
    the frame's far side: on seed 1's scene 40, 2903 of the place areas' 4948 cells read "standing",
    and a box and a drawn box found no room in areas holding four objects."""
    from gripsense.pipeline.perceive import CLOUD_VOXEL_M
    from gripsense.perception.depth_segment import DepthSegmentParams, table_heights, table_plane
    from gripsense.perception.pointcloud import object_cloud, voxel_downsample
    params = DepthSegmentParams()
    heights = table_heights(frame, params, table_plane(frame, params))
    with np.errstate(invalid="ignore"):
        standing = np.isfinite(heights) & (heights > SEEN_ABOVE_TABLE_M)
    return voxel_downsample(object_cloud(frame, standing, T_base_camera), CLOUD_VOXEL_M)


def outline(cloud: np.ndarray, grasp_xy, gap_m: float = GAP_M) -> np.ndarray:
    """The object's seen outline relative to the grasp (x, y), dilated by `gap_m` on a CELL_M raster
    (`next_slot` is given it dilated, `take` marks it as it is: GAP_M between neighbours)."""
    if len(cloud) == 0:
        cloud = np.zeros((1, 3)) + np.r_[np.asarray(grasp_xy)[:2], 0.0]
    rel = np.unique(np.round((cloud[:, :2] - np.asarray(grasp_xy)[:2]) / CELL_M).astype(int), axis=0)
    r = int(np.ceil(gap_m / CELL_M))
    disc = np.array([(a, b) for a in range(-r, r + 1) for b in range(-r, r + 1) if a * a + b * b <= r * r])
    grown = np.unique((rel[:, None, :] + disc[None, :, :]).reshape(-1, 2), axis=0)
    return grown * CELL_M


def turned_grasp(grasp, turn_deg: float):
    """The grasp pose turned `turn_deg` about the vertical through its TCP (the base frame's z), as
    the carry turns it (`motion.planner.plan_pick`'s place_turn_deg); the grasp itself at 0."""
    if turn_deg == 0.0:
        return grasp
    from gripsense.arm.pose import Pose
    from scipy.spatial.transform import Rotation
    return Pose(grasp.position_m, Rotation.from_euler("z", turn_deg, degrees=True) * grasp.rotation)


def turned_about(points: np.ndarray, centre, turn_deg: float) -> np.ndarray:
    """`points` (x, y[, z]) turned `turn_deg` about the vertical through `centre` (x, y)."""
    pts = np.array(points, float, copy=True)
    if turn_deg == 0.0 or len(pts) == 0:
        return pts
    c = np.asarray(centre, float)[:2]
    a = np.radians(turn_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pts[..., :2] = (pts[..., :2] - c) @ R.T + c
    return pts


# What an object rests on, from the scene: what the camera sees just beyond the object's silhouette
# (a ring of pixels SUPPORT_RING_PX wide, SUPPORT_GAP_PX out of its mask: its own edge pixels stay
# out; only its half towards the camera, as the other half sees past the object's top onto the
# table behind what it stands on), as base-frame heights; a low percentile of them (a taller neighbour beside it is not what
# it stands on; the table or the pile's top beneath its lower edge is), never above its own lowest
# seen point. A ring taken from the cleaned cloud's outline instead holds the object's own edge
# points (the cleaning removes them): 1-2 cm for a ball on the bare table in a trial run.
SUPPORT_GAP_PX = 3
SUPPORT_RING_PX = 12
SUPPORT_PERCENTILE = 10.0
SUPPORT_MIN_POINTS = 10
# In clutter the ring of an object on the table still holds neighbours' sides: 0.8-2.3 cm in trial
# runs (seeds 2, 3, bench scene 13), and set down that much low an upright bottle was pressed into
# the table and fell over. So a support under SUPPORT_MIN_M is the table, and a pile's is taken
# SUPPORT_MARGIN_M low (wrong to the safe side: a short drop, never a press).
SUPPORT_MIN_M = 0.03
SUPPORT_MARGIN_M = 0.005
SUPPORT_SIDE_M = 0.01        # its side seen: this much of it below its top, its lowest seen point this near the support
SUPPORT_WALL_M = 0.005       # a ring this much above the object's lowest seen point is walls round it, not its support


def support_ring(frame, mask: np.ndarray, T_base_camera: np.ndarray) -> np.ndarray:
    """The base-frame points the camera sees in a ring round `mask` (`support_height_m`'s input)."""
    import cv2
    from gripsense.perception.pointcloud import object_cloud
    m = np.asarray(mask, np.uint8)
    def grown(px):
        return cv2.dilate(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * px + 1, 2 * px + 1))) > 0
    ring = grown(SUPPORT_GAP_PX + SUPPORT_RING_PX) & ~grown(SUPPORT_GAP_PX)
    points = object_cloud(frame, ring, T_base_camera)
    own = object_cloud(frame, np.asarray(mask, bool), T_base_camera)
    if len(points) == 0 or len(own) == 0:
        return points
    # only the half of the ring towards the camera: behind the object the camera sees past its top,
    # over whatever it stands on, onto the table (the occlusion's shadow)
    eye = np.asarray(T_base_camera, float)[:2, 3]
    middle = np.median(own[:, :2], axis=0)
    return points[np.linalg.norm(points[:, :2] - eye, axis=1) < np.linalg.norm(middle - eye)]


def support_height_m(ring_points: np.ndarray, target_cloud: np.ndarray) -> float:
    """The height above the table (base frame, table z = 0) of what the target rests on, from the
    points seen round it (`support_ring`): 0 on the table, a pile's top under an object lifted off
    it. Set down at the grasp's height above this, the object meets the table instead of falling
    from the pile's height."""
    ring = np.asarray(ring_points, float).reshape(-1, 3)
    target = np.asarray(target_cloud, float).reshape(-1, 3)
    if len(ring) < SUPPORT_MIN_POINTS or len(target) == 0:
        return 0.0
    height = float(np.percentile(ring[:, 2], SUPPORT_PERCENTILE))
    lowest_own = float(np.percentile(target[:, 2], 1.0))
    top = float(np.percentile(target[:, 2], 99.5))
    # corroborated only where the camera sees the object's own side reach down to it: seen by its
    # top alone (its near side hidden behind a neighbour), the ring shows that neighbour's top,
    # which put a box standing on the table 5 cm up (bench scene 13)
    if lowest_own - height > SUPPORT_SIDE_M or top - lowest_own < SUPPORT_SIDE_M:
        return 0.0
    # nor where the ring stands above the object's own lowest seen point: it shows neighbours' walls
    # round a foot they hide, not what the object rests on (a wooden block between a bottle and a
    # box, its foot hidden, had a ring at 6 cm and its lowest point at 3.3 cm; set down 2.8 cm low,
    # then 8.2 cm once the bottle leaned on it, the cup pressed it into the table at 1810 N)
    if height - lowest_own > SUPPORT_WALL_M:
        return 0.0
    height = min(height, lowest_own)
    return height - SUPPORT_MARGIN_M if height >= SUPPORT_MIN_M else 0.0


def fingers_outline(grasp, jaw, opening_m: float | None = None) -> np.ndarray:
    """Where the open fingers stand at the release, relative to the grasp (x, y) on a CELL_M raster:
    across the pads' width (with the jaws' clearance), out to the open fingers' backs, the jaws
    open to `opening_m` (None: the full opening). They come down beside the object and open there,
    so a neighbour placed within it is knocked away."""
    from gripsense.clearing.choose import FINGER_THICKNESS_M
    half_x = jaw.pad_width_m / 2 + jaw.clearance_m
    half_y = (jaw.opening_m if opening_m is None else opening_m) / 2 + FINGER_THICKNESS_M
    u = np.arange(-half_x, half_x + 1e-9, CELL_M / 2)
    v = np.arange(-half_y, half_y + 1e-9, CELL_M / 2)
    U, V = np.meshgrid(u, v, indexing="ij")
    R = grasp.rotation.as_matrix()
    xy = U.ravel()[:, None] * R[:2, 0] + V.ravel()[:, None] * R[:2, 1]
    return np.unique(np.round(xy / CELL_M).astype(int), axis=0) * CELL_M
