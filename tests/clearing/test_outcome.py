"""What happens in and after a clearing attempt: what the object is set down from, a crushed object
left alone, and the verdict given once the placed object has come to rest."""

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from gripsense.clearing.place import support_height_m


def _grid(x0, x1, y0, y1, z, step=0.004) -> np.ndarray:
    xs, ys = np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.c_[X.ravel(), Y.ravel(), np.full(X.size, z)]


def _seen(placements, on_top=None):
    """What the camera sees of objects in the MuJoCo world from 40 cm up, looking down obliquely:
    (frame, T_base_camera, the target's mask, the target's cloud). `on_top`: (index, z) lifts one."""
    from gripsense.camera.synthetic import overhead_view
    from gripsense.clearing.scene import set_object_pose
    from gripsense.perception.pointcloud import object_cloud
    from gripsense.world.camera import WorldCamera
    from gripsense.world.world import World
    w = World(placements[0], others=placements[1:], tcp_pos=(0.0, -0.5, 0.5), seed=0)
    if on_top is not None:
        i, z = on_top
        T = w.object_pose(i)
        T[2, 3] += z
        set_object_pose(w, i, T)
        mujoco.mj_forward(w.model, w.data)
    T_cam = overhead_view(0.28, 0.0, 0.40, tilt_rad=0.3)
    render = WorldCamera(w, T_cam, seed=0).capture_render()
    mask = render.owner == 1
    return render.frame, T_cam, mask, object_cloud(render.frame, mask, T_cam)


def test_an_object_on_the_table_rests_at_zero_even_beside_a_taller_neighbour():
    from gripsense.camera.synthetic import Placement
    from gripsense.clearing.place import support_ring
    from gripsense.objects import get_object
    frame, T, mask, cloud = _seen([Placement(get_object("ball"), 0.28, 0.0),
                                   Placement(get_object("bottle"), 0.28, 0.075)])
    assert support_height_m(support_ring(frame, mask, T), cloud) == pytest.approx(0.0, abs=0.004)


def test_an_object_lying_on_a_pile_rests_at_the_piles_top():
    from gripsense.camera.synthetic import Placement
    from gripsense.clearing.place import support_ring
    from gripsense.objects import get_object
    box = get_object("box")                                        # 12 x 9 x 6 cm, flat on the table
    frame, T, mask, cloud = _seen([Placement(get_object("wooden_block"), 0.28, 0.0, rest="lying"),
                                   Placement(box, 0.28, 0.0)], on_top=(0, box.size_m[2]))
    # a little low (SUPPORT_MARGIN_M: a short drop, never a press)
    assert support_height_m(support_ring(frame, mask, T), cloud) == pytest.approx(box.size_m[2] - 0.005, abs=0.003)


def test_walls_round_an_object_above_its_lowest_seen_point_are_not_its_support():
    """A wooden block between a bottle and a box, its foot hidden by them: the ring round it shows
    their walls (6 cm) above its lowest seen point (3.3 cm). Taken as its support (clipped to that
    point), it was set down 2.8 cm low and pressed into the table: the table is taken instead."""
    target = np.vstack([_grid(0.27, 0.31, -0.02, 0.02, 0.08), _grid(0.27, 0.31, -0.02, -0.02, 0.04)])
    walls = _grid(0.25, 0.33, -0.04, 0.04, 0.07)                     # higher than its foot
    assert support_height_m(walls, target) == 0.0
    pile = _grid(0.25, 0.33, -0.04, 0.04, 0.043)                     # at its foot: what it rests on
    assert support_height_m(pile, target) == pytest.approx(0.04 - 0.005), "never above its lowest point"
    assert support_height_m(pile[:3], target) == 0.0, "too few points seen round it: the table"


def test_a_block_whose_foot_its_neighbours_hide_is_set_down_on_the_table():
    """The three-object scene of test_clear_run (a block touching a bottle, a box beside), seen as
    the clearing loop sees it: the block's support is the table."""
    from clutter_testlib import resting
    from gripsense.clearing import choose as ch
    from gripsense.clearing.place import support_ring
    from gripsense.clearing.scene import ClutterScene, clearing_cell_path
    from gripsense.clearing.segbench import view_of
    from gripsense.config.cell import load_cell
    cell = load_cell(clearing_cell_path())
    scene = ClutterScene(None, (resting(0, "wooden_block", 0.30, -0.045), resting(1, "bottle", 0.30, 0.012),
                                resting(2, "box", 0.245, 0.03, yaw=1.571)))
    frame, T, _, _ = view_of(scene, cell, seed=2)
    block = min(ch.candidates(frame, T, cell), key=lambda c: np.hypot(*(c.middle_xy - [0.30, -0.045])))
    assert support_height_m(support_ring(frame, block.mask, T), block.cloud) == 0.0


def test_an_object_seen_by_its_top_alone_is_not_set_down_on_the_neighbour_in_front():
    """Bench scene 13: a box standing on the table, its near side hidden behind a neighbour 5 cm
    tall, its top alone seen: the ring shows the neighbour's top, and nothing says the box stands on it."""
    top_only = _grid(0.27, 0.31, -0.02, 0.02, 0.06)
    ring = _grid(0.25, 0.33, -0.04, 0.04, 0.052)
    assert support_height_m(ring, top_only) == 0.0


def test_neighbours_sides_a_little_up_round_an_object_on_the_table_are_not_a_pile():
    """In clutter the ring of an object on the table holds neighbours' sides (0.8-2.3 cm seen): set
    down that much low, an upright bottle was pressed into the table and fell over."""
    target = _grid(0.27, 0.31, -0.02, 0.02, 0.2)
    ring = np.vstack([_grid(0.25, 0.33, -0.04, 0.04, 0.02)])
    assert support_height_m(ring, target) == 0.0
    # nor where the ring is higher but the object's own side is seen down to 1.5 cm (the floor
    # applies to what is taken, after the clip to its lowest point: bottles were set down 1-2 cm low)
    bottle = np.vstack([target, _grid(0.27, 0.31, -0.02, -0.02, 0.015)])
    assert support_height_m(_grid(0.25, 0.33, -0.04, 0.04, 0.05), bottle) == 0.0


def test_a_box_seen_only_from_above_is_too_long_for_the_jaws_along_its_length():
    """The box that was crushed: lying, 12 x 9 cm, its cloud only its top (6 cm up), the grasp at its
    middle height. Along its 12 cm the open fingers (10 cm) come down on it: no jaw grasp there."""
    from gripsense.arm.pose import Pose
    from gripsense.clearing.choose import jaw_tries
    from gripsense.grasp.fit import JawGeometry
    from gripsense.world.world import down_rotation
    from scipy.spatial.transform import Rotation
    jaw = JawGeometry()
    top = _grid(0.30 - 0.045, 0.30 + 0.045, -0.06, 0.06, 0.06)           # 9 cm along x, 12 cm along y
    grasp = Pose(np.array([0.30, 0.0, 0.03]), Rotation.from_matrix(down_rotation(0.0)))   # closes along y
    p, cand = SimpleNamespace(grasp=grasp), SimpleNamespace(cloud=top)
    turns = {t.turn_deg: t.width_m for t in jaw_tries(p, cand, np.zeros((0, 3)), jaw, [])}
    assert 0.0 not in turns, "across its 12 cm length the fingers land on the box"
    assert 90.0 in turns and turns[90.0] == pytest.approx(0.09, abs=0.005), "across its 9 cm the jaws fit"


def test_a_jaw_set_down_keeps_its_open_fingers_off_what_was_placed_before():
    """Seed 3's ball, placed, was knocked 18 cm away by the fingers opening round the next object:
    the slot's footprint holds the open fingers, not only the object's outline."""
    from gripsense.arm.pose import Pose
    from gripsense.clearing.loop import _footprint
    from gripsense.clearing.place import CELL_M, PlaceArea, fingers_outline, outline
    from gripsense.config.cell import load_cell
    from gripsense.world.world import down_rotation
    from scipy.spatial.transform import Rotation
    cell = load_cell(None)
    cube = _grid(-0.015, 0.015, -0.015, 0.015, 0.03)                 # a 3 cm cube's top, round the grasp
    grasp = Pose(np.array([0.0, 0.0, 0.015]), Rotation.from_matrix(down_rotation(0.0)))
    choice = SimpleNamespace(perception=SimpleNamespace(cloud=cube, grasp=grasp, tool="parallel"))
    area = PlaceArea(cell)
    own, fingers_around = _footprint(choice, cell)
    first = area.find_slot(own, clear_xy=fingers_around)
    area.take(outline(cube, (0.0, 0.0), gap_m=0.0), first)
    second = area.find_slot(own, clear_xy=fingers_around)
    placed = first + outline(cube, (0.0, 0.0), gap_m=0.0)
    fingers = second + fingers_outline(grasp, cell.gripper.jaw())
    gap = np.min(np.linalg.norm(placed[:, None, :] - fingers[None, :, :], axis=2))
    assert gap >= CELL_M, "the next object's open fingers come down beside it, not on the one placed first"
    cup = SimpleNamespace(perception=SimpleNamespace(cloud=cube, grasp=grasp, tool="vacuum"))
    assert _footprint(cup, cell)[1] is None, "the cup has no fingers to make room for"


def test_a_crushed_object_is_passed_over_and_never_tried_again():
    from gripsense.clearing.loop import _not_crushed, _State
    owner = np.zeros((4, 4), int)
    owner[:2], owner[2:] = 1, 2                                      # world bodies 1 and 2 (scene objects 0, 1)
    masks = [owner == 1, owner == 2]
    cands = [SimpleNamespace(mask=m) for m in masks]
    rig = SimpleNamespace(order=[0, 1], scene=SimpleNamespace(objects=[SimpleNamespace(name="box"),
                                                                       SimpleNamespace(name="ball")]))
    state, said = _State(area=None), []
    assert _not_crushed(cands, owner, rig, state, said.append) == cands
    state.crushed.add(0)
    assert _not_crushed(cands, owner, rig, state, said.append) == [cands[1]]
    assert said == ["passed over: box: crushed in an earlier attempt, left where it lies"]


def test_the_judged_object_is_the_one_the_grasp_is_aimed_at_not_the_masks_larger_part():
    """A wooden block standing on a box of its colour reads as one mask, mostly box; the grasp
    takes the block. The world must judge the block: judged on the box (untouched, so "placed"),
    the carried block counted as dropped outside the place area (bench seed 1 scene 0)."""
    from gripsense.arm.pose import Pose
    from gripsense.camera.frame import Frame, Intrinsics
    from gripsense.clearing.loop import _which
    K = Intrinsics(width=40, height=40, fx=100.0, fy=100.0, cx=20.0, cy=20.0)   # 4 mm a pixel at 40 cm
    depth = np.full((40, 40), 0.40, np.float32)
    frame = Frame(np.zeros((40, 40, 3), np.uint8), depth, K)
    T = np.diag([1.0, -1.0, -1.0, 1.0])
    T[2, 3] = 0.40                                                   # looking straight down from 40 cm
    owner = np.ones((40, 40), int)
    owner[:, 30:] = 2                                                # the block's pixels: a quarter of the mask
    mask = np.ones((40, 40), bool)
    rig = SimpleNamespace(order=[0, 1])
    assert _which(owner, mask, rig) == 0, "by the mask alone: its larger part, the box"
    u = 35                                                           # over the block's pixels
    at = [(u - K.cx) * 0.40 / K.fx, 0.0, 0.0]
    down = Pose.from_rpy_deg(at, [180, 0, 0])
    assert _which(owner, mask, rig, (frame, T, down)) == 1
    away = Pose.from_rpy_deg([0.5, 0.5, 0.0], [180, 0, 0])           # aimed at none of the mask's points
    assert _which(owner, mask, rig, (frame, T, away)) == 0


def test_the_attempt_is_judged_once_the_placed_object_has_come_to_rest():
    """A ball still rolling when the arm is back is judged where it stops, on the run's clock."""
    from contextlib import ExitStack
    from gripsense.camera.synthetic import Placement
    from gripsense.clearing.rig import ClearingRig
    from gripsense.clearing.scene import ClutterObject, ClutterScene
    from gripsense.config.cell import load_cell
    from gripsense.objects import get_object
    spec = get_object("ball")
    T = Placement(spec, 0.28, 0.0).T_base_object
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, T[:3, :3].reshape(9))
    scene = ClutterScene(None, (ClutterObject(0, spec, "upright", tuple(T[:3, 3]), tuple(q)),))
    with ExitStack() as stack:
        rig = ClearingRig(load_cell(None), scene, stack)
        rig.begin_attempt(0, (0.28, 0.0, 0.0))
        rig.tool = "parallel"
        w = rig.world
        body = w._target_body
        dof = int(w.model.jnt_dofadr[w.model.body_jntadr[body]])
        w.data.qvel[dof:dof + 3] = (0.0, 0.15, 0.0)                # rolling off along y
        mujoco.mj_forward(w.model, w.data)
        t0 = rig.clock.now()
        out = rig.outcome()
        v = np.zeros(6)
        mujoco.mj_forward(w.model, w.data)
        mujoco.mj_objectVelocity(w.model, w.data, mujoco.mjtObj.mjOBJ_BODY, body, v, 0)
        assert np.linalg.norm(v[3:]) < 0.005, "judged while it still rolls"
        assert rig.clock.now() - t0 == pytest.approx(out["settled_s"], abs=0.01) and out["settled_s"] > 0.1
        assert out["place_error_m"] > 0.03, "where it stopped rolling, not where it was let go"


def test_nothing_is_set_down_where_the_camera_sees_an_object_the_run_did_not_place():
    """Seed 2's box slid out of the pick area into the place area's edge, unplaced, and the next
    set-down there knocked it 14 cm on: what is seen standing in the area blocks a slot too."""
    from gripsense.clearing.place import PlaceArea, outline
    from gripsense.config.cell import load_cell
    cube = _grid(-0.015, 0.015, -0.015, 0.015, 0.03)
    area = PlaceArea(load_cell(None))
    first = area.find_slot(outline(cube, (0.0, 0.0)))
    stray = _grid(first[0] - 0.02, first[0] + 0.02, first[1] - 0.02, first[1] + 0.02, 0.04)
    second = area.find_slot(outline(cube, (0.0, 0.0)), seen=stray)
    # the cube (1.5 cm half side, 1 cm gap) clear of the stray one (2 cm half side)
    assert second is not None and np.max(np.abs(np.asarray(second) - first)) >= 0.045
    assert np.allclose(area.find_slot(outline(cube, (0.0, 0.0))), first), "seen is for this slot only, never marked used"


def test_depth_noise_over_the_bare_place_area_blocks_no_slot():
    """Single points a centimetre or two over the bare table (depth noise, flying pixels), one per
    few cells, stand for nothing: the slots round them stay free, as with nothing seen at all."""
    from gripsense.clearing.place import PlaceArea, outline
    from gripsense.config.cell import load_cell
    cube = _grid(-0.015, 0.015, -0.015, 0.015, 0.03)
    area = PlaceArea(load_cell(None))
    first = area.find_slot(outline(cube, (0.0, 0.0)))
    rng = np.random.default_rng(4)
    speckles = np.c_[first + rng.uniform(-0.06, 0.06, (40, 2)), rng.uniform(0.011, 0.02, 40)]
    speckles = speckles[np.argsort(speckles[:, 0])][::3]           # isolated: at most a few per neighbourhood
    assert np.allclose(area.find_slot(outline(cube, (0.0, 0.0)), seen=speckles), first)


def test_the_carry_is_high_enough_for_the_hanging_object_to_clear_what_is_left():
    """Seed 1: a bottle held 11 cm above its base, carried at the cell's 0.20 m, swept a cube and the
    cup on it (top 14.5 cm) off the pick area. The carry rises so its bottom clears them by 3 cm."""
    from gripsense.clearing.loop import CARRY_CLEARANCE_M, carry_height_m
    from gripsense.config.cell import load_cell
    cell = load_cell(None)
    p = SimpleNamespace(grasp=SimpleNamespace(position_m=np.array([0.31, -0.087, 0.108])), tool="parallel")
    pile = SimpleNamespace(cloud=_grid(0.28, 0.31, 0.03, 0.09, 0.145), top_z_m=0.145)
    low = SimpleNamespace(cloud=_grid(0.28, 0.31, 0.03, 0.09, 0.02), top_z_m=0.02)
    assert carry_height_m(SimpleNamespace(perception=p), [pile], 0.0, cell) == pytest.approx(0.145 + 0.108 + CARRY_CLEARANCE_M)
    assert carry_height_m(SimpleNamespace(perception=p), [low], 0.0, cell) == cell.motion.transfer_height_m
    tower = SimpleNamespace(cloud=_grid(0.28, 0.31, 0.03, 0.09, 0.40), top_z_m=0.40)
    ceiling = cell.workspace.z_m[1] - 0.175 - 0.02                     # the flange stays in the workspace
    assert carry_height_m(SimpleNamespace(perception=p), [tower], 0.0, cell) == pytest.approx(ceiling)


def test_the_lift_rises_to_the_carry_height_only_where_a_neighbour_stands_in_the_way():
    """Seed 1 scene 2: a wooden block standing 16 cm high beside a bottle held 11 cm up. After the
    cell's 10 cm lift the bottle's bottom is 10 cm up, and the carry rising on the diagonal from
    there swept the block off the table. Beside low objects the plain lift clears them."""
    from gripsense.clearing.loop import lift_to_carry
    from gripsense.config.cell import load_cell
    cell = load_cell(None)
    block = SimpleNamespace(top_z_m=0.162)
    low = SimpleNamespace(top_z_m=0.05)
    assert lift_to_carry([low, block], 0.0, cell)
    assert not lift_to_carry([low], 0.0, cell)
    assert not lift_to_carry([], 0.0, cell)
    # lifted off a 6 cm pile, its bottom is 16 cm up after the lift: a 10 cm neighbour is cleared
    assert not lift_to_carry([SimpleNamespace(top_z_m=0.10)], 0.06, cell)


def test_once_the_first_place_area_is_full_the_next_slot_is_in_the_second():
    """The clearing cell's second place area (`more_positions_m`, beside the pick area's other edge):
    packed from its own far corner once the first has no room; both count as a place area."""
    from gripsense.clearing.place import PlaceArea, outline
    from gripsense.clearing.scene import clearing_cell_path
    from gripsense.config.cell import load_cell
    cell = load_cell(clearing_cell_path())
    assert cell.place.more_positions_m == ((0.15, -0.22, 0.0),)
    cube = _grid(-0.03, 0.03, -0.03, 0.03, 0.06)
    area, slots = PlaceArea(cell), []
    while (slot := area.find_slot(outline(cube, (0.0, 0.0)))) is not None:
        area.take(outline(cube, (0.0, 0.0), gap_m=0.0), slot)
        slots.append(slot)
    sides = [np.sign(s[1]) for s in slots]
    first_minus = sides.index(-1.0)
    assert first_minus >= 4 and all(v > 0 for v in sides[:first_minus]) and all(v < 0 for v in sides[first_minus:])
    assert slots[first_minus][1] < -0.25, "the second area is packed from its corner far from the pick area"
    assert area.contains((0.2, -0.25)) and area.contains((0.2, 0.25)) and not area.contains((0.2, 0.0))


def test_a_slot_the_arm_cannot_carry_to_is_passed_over():
    """At carry height the Lite 6 with the jaws reaches about 0.40 m from its base, low down 0.44 m:
    a slot in the place area's outer band would be refused by the planner after it was chosen."""
    from gripsense.arm.pose import Pose
    from gripsense.clearing.loop import slot_reachable
    from gripsense.clearing.place import PlaceArea, outline
    from gripsense.clearing.scene import clearing_cell_path
    from gripsense.config.cell import load_cell
    from gripsense.world.world import down_rotation
    from scipy.spatial.transform import Rotation
    cell = load_cell(clearing_cell_path())
    grasp = Pose(np.array([0.25, 0.0, 0.03]), Rotation.from_matrix(down_rotation(0.0)))
    p = SimpleNamespace(grasp=grasp, tool="parallel")
    assert slot_reachable(p, (0.15, 0.25), 0.20, 0.0, cell)
    assert not slot_reachable(p, (0.25, 0.33), 0.30, 0.0, cell), "0.41 m out, carried at 0.30 m"
    cube = _grid(-0.015, 0.015, -0.015, 0.015, 0.03)
    far = lambda s: float(np.hypot(*s)) < 0.35
    slot = PlaceArea(cell).find_slot(outline(cube, (0.0, 0.0)), reachable=far)
    assert slot is not None and np.hypot(*slot) < 0.35
    assert PlaceArea(cell).find_slot(outline(cube, (0.0, 0.0)), reachable=lambda s: False) is None


def test_an_object_pushed_into_a_place_area_unplaced_is_not_cleared(tmp_path):
    """Cleared counts what a successful attempt placed: the second place area lies beside the pick
    area's edge, and an object pushed off there is dropped outside, not cleared."""
    from contextlib import ExitStack
    from gripsense.clearing.loop import ClearResult, _tally
    from gripsense.clearing.place import PlaceArea
    from gripsense.clearing.rig import ClearingRig
    from gripsense.clearing.scene import ClutterObject, ClutterScene, clearing_cell_path
    from gripsense.config.cell import load_cell
    from gripsense.objects import get_object
    cell = load_cell(clearing_cell_path())
    scene = ClutterScene(None, (ClutterObject(0, get_object("wooden_block"), "upright", (0.25, 0.0, 0.0), (1, 0, 0, 0)),
                                ClutterObject(1, get_object("wooden_block"), "upright", (0.22, -0.22, 0.0), (1, 0, 0, 0))))
    with ExitStack() as stack:
        rig = ClearingRig(cell, scene, stack, seed=0)
        rig.read_poses()
        result = ClearResult(objects=2)
        _tally(result, rig, PlaceArea(cell), cell)
    assert [f["where"] for f in result.final] == ["pick", "elsewhere"]
    assert result.cleared == 0 and result.dropped_outside == 1


def test_a_slot_whose_carry_the_planner_refuses_is_passed_over_and_not_held_against_the_grasp():
    """Bench scene 8's box, taken by the cup on a face tilted 27 deg: every slot of the second place
    area but one puts a singularity or the reach on its carry (the wrist would flip), while the first
    area's plan. A refused slot is passed over for the next; with none plannable the object has no room (not
    a failed attempt of the object or the tool, which the loop would remember against the cup)."""
    from gripsense.arm.pose import Pose
    from gripsense.clearing.loop import SLOT_PLANS, _plannable_slot
    from gripsense.clearing.place import CELL_M, PlaceArea, outline
    from gripsense.clearing.rig import attempt_cell
    from gripsense.clearing.scene import clearing_cell_path
    from gripsense.config.cell import load_cell
    from gripsense.motion.planner import plan_pick
    from scipy.spatial.transform import Rotation
    cell = load_cell(clearing_cell_path())
    grasp = Pose(np.array([0.293, 0.082, 0.06]), Rotation.from_euler("xyz", [-153.63, -0.25, -134.88], degrees=True))
    top = _grid(0.263, 0.323, 0.037, 0.127, 0.06)
    choice = SimpleNamespace(perception=SimpleNamespace(grasp=grasp, tool="vacuum", cloud=top))
    own = outline(top, grasp.position_m)
    area, lines = PlaceArea(cell), []
    slot = _plannable_slot(area, choice, own, None, None, 0.0, 0.2, cell, lines.append)
    assert slot is not None and slot[1] > 0
    plan_pick(grasp, "vacuum", attempt_cell(cell, (*slot, 0.0), 0.2), place_position_m=(*slot, 0.0), object_top_z_m=0.06)
    ys = area.origin[1] + CELL_M * np.arange(area.usable.shape[1])
    area.used[:, ys > 0] = True                     # the first area full: only the second is left
    lines.clear()
    second = _plannable_slot(area, choice, own, None, None, 0.0, 0.2, cell, lines.append)
    assert second is not None and second[1] < 0
    plan_pick(grasp, "vacuum", attempt_cell(cell, (*second, 0.0), 0.2), place_position_m=(*second, 0.0), object_top_z_m=0.06)
    assert 1 <= len(lines) < SLOT_PLANS and all("passed over: pick plan" in line for line in lines), lines
    # refusals only: every cell used but those of the second area's slots whose carry the planner
    # refuses (a band of them, where the line to the place crosses the wrist's singularity)
    from gripsense.clearing.loop import PLACE_STEPS, slot_reachable
    from gripsense.motion.planner import PlanError

    def refused(s) -> bool:
        if not slot_reachable(choice.perception, s, 0.2, 0.0, cell):
            return False
        try:
            plan_pick(grasp, "vacuum", attempt_cell(cell, (*s, 0.0), 0.2), place_position_m=(*s, 0.0),
                      object_top_z_m=0.06)
        except PlanError as exc:
            return exc.pose in PLACE_STEPS
        return False
    band = [np.array(s) for s in ((0.12, -0.18), (0.18, -0.18), (0.24, -0.18), (0.15, -0.24), (0.21, -0.24),
                                  (0.27, -0.24))]
    assert all(refused(s) for s in band)
    area.used[:] = True
    for s in band:
        area.used[area._cells(own, s)] = False
    lines.clear()
    assert _plannable_slot(area, choice, own, None, None, 0.0, 0.2, cell, lines.append) is None
    assert len(lines) == SLOT_PLANS, lines


def test_the_place_error_is_measured_from_where_the_middle_should_rest_not_from_the_tcps_slot():
    """An object grasped 6 cm from its middle and carried without turning rests 6 cm from the slot
    the TCP went to: that is where it should be, not a 60 mm place error (`WorldRig.outcome`
    measures from `place_target_xy`)."""
    from contextlib import ExitStack
    from gripsense.clearing.rig import ClearingRig
    from gripsense.clearing.scene import ClutterObject, ClutterScene, clearing_cell_path
    from gripsense.config.cell import load_cell
    from gripsense.objects import get_object
    cell = load_cell(clearing_cell_path())
    block = ClutterObject(0, get_object("wooden_block"), "upright", (0.20, 0.25, 0.0), (1, 0, 0, 0))
    with ExitStack() as stack:
        rig = ClearingRig(cell, ClutterScene(None, (block,)), stack, seed=0)
        rig.begin_attempt(0, (0.20, 0.25, 0.0))
        assert np.allclose(rig.place_target_xy(), (0.20, 0.25))
        rig.begin_attempt(0, (0.14, 0.25, 0.0), rest_xy_m=(0.20, 0.25))
        assert np.allclose(rig.place_target_xy(), (0.20, 0.25))


def test_a_cup_grasp_just_past_the_pick_areas_edge_is_planned_and_one_further_is_not():
    """An object dropped into the pick area rests partly past its edge (bench scene 2's box: its cup
    grasp 5 mm past it, too wide for the jaws, never tried). A clearing attempt grasps within the
    candidates' 2 cm slack round the pick area; the workspace bounds it as every pose."""
    import pytest as _pytest
    from gripsense.arm.pose import Pose
    from gripsense.clearing.rig import attempt_cell
    from gripsense.clearing.scene import clearing_cell_path
    from gripsense.config.cell import load_cell
    from gripsense.motion.planner import PlanError, plan_pick
    from scipy.spatial.transform import Rotation
    cell = load_cell(clearing_cell_path())
    down = Rotation.from_euler("x", 180.0, degrees=True)
    edge = cell.pick_area.x_m[1]
    attempt = attempt_cell(cell, (0.15, 0.25, 0.0))
    plan_pick(Pose(np.array([edge + 0.015, 0.0, 0.06]), down), "vacuum", attempt, object_top_z_m=0.06)
    with _pytest.raises(PlanError, match="outside the pick area"):
        plan_pick(Pose(np.array([edge + 0.015, 0.0, 0.06]), down), "vacuum", cell, place_position_m=(0.15, 0.25, 0.0))
    with _pytest.raises(PlanError, match="outside the pick area"):
        plan_pick(Pose(np.array([edge + 0.03, 0.0, 0.06]), down), "vacuum", attempt, object_top_z_m=0.06)
