"""Target and tool choice's geometry (the fingers' sweep, turns, memory) and the place area's packing."""

from types import SimpleNamespace

import numpy as np
import pytest

from gripsense.arm.pose import Pose
from gripsense.clearing.choose import BLOCKING_POINTS, Candidate, jaw_tries, jaw_width_m, jaws_blocked
from gripsense.clearing.place import GAP_M, PlaceArea, outline
from gripsense.clearing.scene import clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.grasp.fit import JawGeometry
from gripsense.world.world import down_rotation
from scipy.spatial.transform import Rotation

JAW = JawGeometry()


def _down(x, y, z, yaw=0.0) -> Pose:
    return Pose(np.array([x, y, z]), Rotation.from_matrix(down_rotation(yaw)))


def _block(centre, half, step=0.003) -> np.ndarray:
    axes = [np.arange(c - h, c + h + 1e-9, step) for c, h in zip(centre, half)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def test_a_neighbour_beside_the_jaws_blocks_them_and_one_beyond_does_not():
    g = _down(0.3, 0.0, 0.03)                          # the jaws close along base y at yaw 0
    beside = _block((0.3, 0.04, 0.03), (0.01, 0.005, 0.02))      # where a finger comes down
    beyond = _block((0.3, 0.12, 0.03), (0.01, 0.005, 0.02))      # past the open finger's back
    along = _block((0.36, 0.0, 0.03), (0.01, 0.01, 0.02))        # beside the pads' width, not in a finger
    assert jaws_blocked(g, 0.04, beside, JAW) >= BLOCKING_POINTS
    assert jaws_blocked(g, 0.04, beyond, JAW) == 0
    assert jaws_blocked(g, 0.04, along, JAW) == 0


def test_the_jaws_turn_to_a_free_side_and_never_repeat_a_failed_turn():
    target = _block((0.3, 0.0, 0.03), (0.02, 0.02, 0.03))
    cand = Candidate(1, np.zeros((2, 2), bool), target, 0.06, np.array([0.3, 0.0]))
    p = SimpleNamespace(grasp=_down(0.3, 0.0, 0.03))
    neighbour = _block((0.3, 0.045, 0.03), (0.012, 0.004, 0.02))   # touching it across the network's jaws
    tries = jaw_tries(p, cand, neighbour, JAW, failed_yaws=[])
    free = [t for t in tries if t.blocked < BLOCKING_POINTS]
    assert tries[0].turn_deg == 0.0 and tries[0].blocked >= BLOCKING_POINTS
    assert free and abs(free[0].turn_deg) >= 45.0
    turn = np.radians(free[0].turn_deg)             # a 4 cm square is 4 (|cos| + |sin|) cm across
    assert jaw_width_m(free[0].grasp, target, JAW) == pytest.approx(0.04 * (abs(np.cos(turn)) + abs(np.sin(turn))),
                                                                    abs=0.004)
    again = jaw_tries(p, cand, neighbour, JAW, failed_yaws=[free[0].turn_deg])
    assert all(abs((t.turn_deg - free[0].turn_deg + 90) % 180 - 90) >= 20.0 for t in again)


def test_an_object_wider_than_the_jaws_open_has_no_jaw_grasp():
    target = _block((0.3, 0.0, 0.03), (0.07, 0.07, 0.02), step=0.005)
    cand = Candidate(1, np.zeros((2, 2), bool), target, 0.05, np.array([0.3, 0.0]))
    assert jaw_tries(SimpleNamespace(grasp=_down(0.3, 0.0, 0.03)), cand, np.zeros((0, 3)), JAW, []) == []


def test_a_grasp_with_nothing_of_the_target_between_the_fingers_is_no_jaw_grasp():
    """Seed 1: a flying point over a 23-point rim arc put the TCP 5 cm above it; the tips passed over
    all of it and the jaws closed on nothing (3 tries). The same grasp lowered onto it is kept."""
    arc = _block((0.3, 0.0, 0.09), (0.006, 0.002, 0.002))
    cand = Candidate(1, np.zeros((2, 2), bool), arc, 0.092, np.array([0.3, 0.0]))
    high = SimpleNamespace(grasp=_down(0.3, 0.0, 0.15))            # the tips 25 mm below: at 0.125 m
    assert jaw_tries(high, cand, np.zeros((0, 3)), JAW, []) == []
    low = SimpleNamespace(grasp=_down(0.3, 0.0, 0.09))
    assert jaw_tries(low, cand, np.zeros((0, 3)), JAW, []), "the fingers round it close on it"
    # a 22-point piece of a pen, 2 of its points (stray, high) between the fingers
    piece = np.vstack([_block((0.3, 0.0, 0.005), (0.009, 0.003, 0.0)), [[0.3, 0.0, 0.20], [0.3, 0.002, 0.201]]])
    assert len(piece) >= 20
    stray = Candidate(1, np.zeros((2, 2), bool), piece, 0.2, np.array([0.3, 0.0]))
    assert jaw_tries(SimpleNamespace(grasp=_down(0.3, 0.0, 0.21)), stray, np.zeros((0, 3)), JAW, []) == []


def test_the_place_area_packs_side_by_side_without_overlap_until_full():
    area = PlaceArea(load_cell(None))
    disc = np.array([[0.04 * np.cos(t), 0.04 * np.sin(t), 0.0] for t in np.linspace(0, 2 * np.pi, 60)])
    placed = []
    while (slot := area.find_slot(outline(disc, (0.0, 0.0)))) is not None:
        area.take(outline(disc, (0.0, 0.0), gap_m=0.0), slot)
        placed.append(slot)
        assert len(placed) < 40
    assert len(placed) >= 4
    gaps = [np.hypot(*(a - b)) for i, a in enumerate(placed) for b in placed[:i]]
    assert min(gaps) >= 2 * 0.04 + GAP_M - 0.006          # never stacked, never touching (raster: one cell)
    assert all(area.contains(s) for s in placed)


def test_a_slot_whose_object_was_lost_over_it_is_taken_but_not_counted_placed():
    area = PlaceArea(load_cell(clearing_cell_path()))
    box = outline(_block((0.0, 0.0, 0.02), (0.03, 0.02, 0.02)), np.zeros(3), gap_m=0.0)
    first = area.find_slot(box)
    area.take(box, first, placed=False)
    assert area.placed == 0
    second = area.find_slot(box)
    assert second is not None and np.hypot(*(np.asarray(second)[:2] - np.asarray(first)[:2])) >= 0.04, \
        "the next object is not set down onto the one lost there"


def test_restart_judge_watches_the_target_from_where_it_was_moved():
    from gripsense.clearing.scene import set_object_pose
    from gripsense.objects import get_object
    from gripsense.world.world import World
    w = World(get_object("wooden_block"), tcp_pos=(0.0, -0.5, 0.5), seed=0)
    T = w.object_pose(0)
    T[0, 3] += 0.05                        # moved by hand, before anything touches it
    set_object_pose(w, 0, T)
    w.restart_judge()
    w.run(0.05)
    assert not w.judge().pushed, "a target moved before the judge starts is not pushed"


def test_touching_objects_of_two_colours_are_split_and_shading_alone_splits_nothing():
    from gripsense.clearing.choose import colour_split
    rgb = np.full((120, 160, 3), 140, np.uint8)
    labels = np.zeros((120, 160), np.int32)
    labels[20:100, 20:140] = 1                       # one depth object: two boxes touching at one height
    shade = np.linspace(0.6, 1.0, 60)[None, :, None]  # Lambert shading across the left box
    rgb[20:100, 20:80] = (np.array([40, 90, 200]) * shade).astype(np.uint8)
    rgb[20:100, 80:140] = (200, 120, 60)
    parts = colour_split(rgb, labels, 1)
    assert len(parts) == 2
    assert sorted(int(p[:, :80].sum() > p[:, 80:].sum()) for p in parts) == [0, 1]
    rgb[20:100, 80:140] = rgb[20:100, 20:80]          # one colour, shaded: one object
    assert len(colour_split(rgb, labels, 1)) == 1


def test_a_colour_part_smaller_than_the_depth_segmenters_smallest_object_is_no_object():
    """Seed 1: a paper cup's rim arc (62 px), cut off its inside by the colour edge, was tried as an
    object of its own, and the jaws closed on nothing."""
    from gripsense.clearing.choose import COLOUR_PART_MIN_PX, colour_split
    rgb = np.full((120, 160, 3), 140, np.uint8)
    labels = np.zeros((120, 160), np.int32)
    labels[20:100, 20:140] = 1
    rgb[20:100, 20:140] = (40, 90, 200)
    rgb[22:30, 30:50] = (230, 230, 230)               # a patch of another colour: 64 px inside its colour edge
    assert 64 < COLOUR_PART_MIN_PX
    parts = colour_split(rgb, labels, 1)
    assert len(parts) == 1 and parts[0].sum() > 0.9 * (labels == 1).sum()
    rgb[20:100, 80:140] = (200, 120, 60)              # a real second object still splits off
    assert len(colour_split(rgb, labels, 1)) == 2
