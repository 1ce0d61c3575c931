"""A jaw grasp the planner would refuse (outside the pick area) slides along the pads onto the part of the object inside it."""

import numpy as np
from scipy.spatial.transform import Rotation

from gripsense.arm.pose import Pose
from gripsense.clearing.choose import AREA_INSIDE_M, slid_inside
from gripsense.config.cell import Box
from gripsense.grasp.fit import JawGeometry
from gripsense.world.world import down_rotation

JAW = JawGeometry()
AREA = Box(x_m=(0.22, 0.33), y_m=(-0.09, 0.09))


def _down(x, y, z, yaw_deg=0.0) -> Pose:
    return Pose(np.array([x, y, z]), Rotation.from_matrix(down_rotation(np.radians(yaw_deg))))


def _lying_cylinder(x0, x1, r=0.03, step=0.003) -> np.ndarray:
    """Its visible upper half, axis along base x at height r."""
    xs, ts = np.meshgrid(np.arange(x0, x1, step), np.linspace(0, np.pi, 30))
    return np.stack([xs.ravel(), r * np.cos(ts.ravel()), r + r * np.sin(ts.ravel())], axis=1)


def test_a_grasp_past_the_area_edge_slides_along_the_object_and_is_centred_on_it():
    cloud = _lying_cylinder(0.29, 0.37) + [0.0, 0.004, 0.0]     # its middle inside the area, its end outside
    g = _down(0.35, 0.0, 0.03)
    pads = g.rotation.as_matrix()[:, 0]
    assert abs(pads[0]) > 0.99                                    # the pads' width axis along the object here
    moved, slide = slid_inside(g, cloud, AREA, JAW)
    assert moved.position_m[0] <= AREA.x_m[1] - AREA_INSIDE_M + 1e-9
    assert 0.02 <= slide <= 0.025
    assert abs(moved.position_m[1] - 0.004) < 0.002               # centred between the pads on the object


def test_a_grasp_inside_is_kept_and_one_that_cannot_slide_in_is_refused():
    cloud = _lying_cylinder(0.25, 0.31)
    g = _down(0.28, 0.0, 0.03)
    assert slid_inside(g, cloud, AREA, JAW) == (g, 0.0)
    across = _down(0.35, 0.0, 0.03, yaw_deg=90.0)                 # the pads' axis along y: no slide gets it in x
    assert slid_inside(across, _lying_cylinder(0.33, 0.37), AREA, JAW) is None
    off_object = _down(0.36, 0.0, 0.03)                           # slid in, nothing of the object between the pads
    assert slid_inside(off_object, _lying_cylinder(0.345, 0.40), AREA, JAW) is None


def test_a_lying_cup_whose_rim_is_past_the_area_edge_is_still_taken_with_the_jaws():
    """The cup lies with its open end beyond the pick area's far edge, its middle inside (as seed 3's
    drawn_cup): the network grasps its rim, outside; the choice slides the grasp onto its body."""
    from gripsense.clearing import choose as ch
    from gripsense.clearing.scene import ClutterObject, ClutterScene
    from gripsense.clearing.segbench import view_of
    from gripsense.config.cell import load_cell
    from gripsense.objects import get_object
    cell = load_cell(None)
    cup = get_object("paper_cup")
    tilt = np.degrees(np.arctan2(cup.radius_m - cup.bottom_radius_m, cup.height_m))   # lies on its slanted side
    q = Rotation.from_euler("y", 90 - tilt, degrees=True).as_quat()
    lying = ClutterObject(0, cup, "lying", (0.27, 0.0, cup.bottom_radius_m), (q[3], q[0], q[1], q[2]))
    frame, T, _, _ = view_of(ClutterScene(None, (lying,)), cell, seed=0)
    cands = ch.candidates(frame, T, cell)
    assert len(cands) == 1 and cands[0].middle_xy[0] < cell.pick_area.x_m[1]
    choice = ch.choose(frame, T, cands, [], "both", cell.gripper.jaw(), cell.pick_area)
    assert choice is not None, ch.LAST_SKIPPED
    assert cell.pick_area.contains(list(choice.perception.grasp.position_m[:2]) + [0.0])


def _one_scene(objects, cell_path=None):
    from gripsense.clearing.scene import ClutterObject, ClutterScene
    from gripsense.clearing.segbench import view_of
    from gripsense.config.cell import load_cell
    from gripsense.objects import get_object
    cell = load_cell(cell_path)
    scene = ClutterScene(None, tuple(ClutterObject(i, get_object(name), "upright", xyz, (1.0, 0.0, 0.0, 0.0))
                                     for i, (name, xyz) in enumerate(objects)))
    frame, T, _, _ = view_of(scene, cell, seed=0)
    return cell, frame, T


def test_an_object_that_failed_its_tries_is_left_and_a_refused_plan_is_not_a_try():
    from gripsense.clearing import choose as ch
    cell, frame, T = _one_scene([("wooden_block", (0.27, 0.0, 0.0))])
    cands = ch.candidates(frame, T, cell)
    assert len(cands) == 1
    here = cands[0].middle_xy
    refused = [(here, "parallel", 0.0, False, None), (here, "vacuum", 0.0, False, None)]   # the planner refused: nothing moved
    assert ch.choose(frame, T, cands, refused, "both", cell.gripper.jaw(), cell.pick_area) is not None
    tried = [(here, "vacuum", 0.0, True, None), (here, "parallel", 45.0, True, None)][:ch.MAX_TRIES_PER_OBJECT]
    assert ch.choose(frame, T, cands, tried, "both", cell.gripper.jaw(), cell.pick_area) is None
    assert any("failed 2 times" in line for line in ch.LAST_SKIPPED), ch.LAST_SKIPPED


def test_when_nothing_is_free_a_grasp_whose_finger_goes_through_a_neighbour_is_not_forced():
    """A block with a block on each of its four sides, 8 mm away (the fingers are 1 cm thick): every
    turn of the jaws sweeps a neighbour; none is tried rather than one pushed through a neighbour."""
    from gripsense.clearing import choose as ch
    from gripsense.clearing.scene import clearing_cell_path
    step = 0.05 + 0.008                           # the blocks are 5 cm square
    cell, frame, T = _one_scene([("wooden_block", (0.25 + dx, dy, 0.0))
                                 for dx, dy in ((0, 0), (step, 0), (-step, 0), (0, step), (0, -step))],
                                clearing_cell_path())
    cands = ch.candidates(frame, T, cell)
    assert len(cands) == 5
    tried = [(c.middle_xy, "parallel", 0.0, True, None) for c in cands if np.hypot(*(c.middle_xy - [0.25, 0.0])) > 0.03
             for _ in range(ch.MAX_TRIES_PER_OBJECT)]     # the four outer blocks failed their tries: the middle is left
    choice = ch.choose(frame, T, cands, tried, "jaw", cell.gripper.jaw(), cell.pick_area)
    assert choice is None, choice and choice.skipped
    assert any(f"more than {ch.FORCED_MAX_POINTS}" in line for line in ch.LAST_SKIPPED), ch.LAST_SKIPPED


def test_an_object_that_failed_its_tries_and_fell_elsewhere_is_known_by_its_look():
    """A pen dropped after a failed lift lands a few cm off (tried 4 times, a "new" object at each
    place): its colour, extents and top say it is the one that failed; another object is not."""
    from gripsense.clearing import choose as ch
    from gripsense.clearing.scene import clearing_cell_path
    cell, frame, T = _one_scene([("wooden_block", (0.22, -0.05, 0.0)), ("bottle", (0.29, 0.06, 0.0))],
                                clearing_cell_path())
    cands = ch.candidates(frame, T, cell)
    block = min(cands, key=lambda c: np.hypot(*(c.middle_xy - [0.22, -0.05])))
    bottle = next(c for c in cands if c is not block)
    assert ch.same_look(block.look, block.look) and not ch.same_look(block.look, bottle.look)
    elsewhere = bottle.middle_xy + [-0.08, 0.0]               # where the bottle (the taller: first) lay when it failed
    tried = [(elsewhere, "parallel", 0.0, True, bottle.look), (elsewhere, "parallel", 45.0, True, bottle.look)]
    choice = ch.choose(frame, T, cands, tried, "both", cell.gripper.jaw(), cell.pick_area)
    assert choice is not None and choice.candidate is block, choice and choice.skipped
    assert any("failed 2 times" in line for line in choice.skipped), choice.skipped
