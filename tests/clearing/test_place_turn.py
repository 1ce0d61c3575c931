"""An object with no room in the place area as it lies is turned about the vertical in the carry to fit."""

import json
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripsense.arm.pose import Pose
from gripsense.camera.synthetic import Placement
from gripsense.clearing.loop import PLACE_TURNS_DEG, ClearOptions, _footprint, _plannable_slot, _turned_slot, run_clear
from gripsense.clearing.place import PlaceArea, outline, turned_about
from gripsense.clearing.rig import attempt_cell
from gripsense.clearing.scene import ClutterObject, ClutterScene, clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.family import draw_object
from gripsense.motion.planner import plan_pick

LONG_M = 0.22                      # 22 cm: the areas' 20 cm across the pick area's side does not take it along y


def _top(x, y, length, width, z, step=0.004):
    """A long flat top along y (base frame points)."""
    xs, ys = np.arange(x - width / 2, x + width / 2 + 1e-9, step), np.arange(y - length / 2, y + length / 2 + 1e-9, step)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.c_[X.ravel(), Y.ravel(), np.full(X.size, z)]


def test_turned_about_turns_points_about_the_vertical_through_the_centre():
    pts = np.array([[0.31, 0.0, 0.05], [0.25, 0.06, 0.0]])
    out = turned_about(pts, (0.25, 0.0), 90.0)
    assert np.allclose(out, [[0.25, 0.06, 0.05], [0.19, 0.0, 0.0]])
    assert np.allclose(turned_about(np.array([0.31, 0.0]), (0.25, 0.0), -90.0), [0.25, -0.06])
    assert np.array_equal(turned_about(pts, (0.25, 0.0), 0.0), pts)


@pytest.mark.parametrize("tool", ["parallel", "vacuum"])
def test_a_long_object_with_no_room_as_it_lies_gets_a_turned_slot_the_planner_carries_it_to(tool):
    cell = load_cell(clearing_cell_path())
    grasp = Pose(np.array([0.25, 0.0, 0.03]), Rotation.from_euler("x", 180.0, degrees=True))
    top = _top(0.25, 0.0, LONG_M, 0.05, 0.04)
    choice = SimpleNamespace(perception=SimpleNamespace(grasp=grasp, tool=tool, cloud=top))
    area, lines = PlaceArea(cell), []
    own, fingers = _footprint(choice, cell)
    assert _plannable_slot(area, choice, own, fingers, None, 0.0, 0.2, cell, lines.append) is None, \
        "as it lies it fits no slot"
    found = _turned_slot(area, choice, None, None, 0.0, 0.2, cell, lines.append)
    assert found is not None
    slot, turn = found
    assert turn in PLACE_TURNS_DEG and turn != 0.0
    assert any(f"turned {turn:g} deg" in line for line in lines)
    # the turned footprint lies on free cells of a place area, and the object is marked there turned
    turned_own, _ = _footprint(choice, cell, None, turn)
    cells = area._cells(turned_own, slot)
    assert cells is not None and area.usable[cells].all()
    area.take(outline(turned_about(top, grasp.position_m, turn), grasp.position_m, gap_m=0.0), slot)
    assert area.used.sum() > 0
    # the planner carries it so: the tool keeps the grasp's rotation to the lift and is turned about the
    # vertical by `turn` from the transfer on (the approach's tilt kept)
    plan = plan_pick(grasp, tool, attempt_cell(cell, (*slot, 0.0), 0.2), place_position_m=(*slot, 0.0),
                     object_top_z_m=0.04, place_turn_deg=turn)
    steps = {s.name: s for s in plan.steps}
    first = plan.grasp.rotation
    assert np.allclose(steps["lift"].pose.rotation.as_matrix(), first.as_matrix(), atol=1e-9)
    for name in ("transfer", "place", "retreat"):
        rel = steps[name].pose.rotation * first.inv()
        assert np.allclose(rel.as_rotvec(), [0.0, 0.0, np.radians(turn)], atol=1e-6), name
    assert np.allclose(steps["place"].pose.position_m[:2], slot)


def test_an_object_that_fits_as_it_lies_is_not_turned():
    cell = load_cell(clearing_cell_path())
    grasp = Pose(np.array([0.25, 0.0, 0.03]), Rotation.from_euler("x", 180.0, degrees=True))
    choice = SimpleNamespace(perception=SimpleNamespace(grasp=grasp, tool="vacuum", cloud=_top(0.25, 0.0, 0.08, 0.05, 0.04)))
    slot, turn = _turned_slot(PlaceArea(cell), choice, None, None, 0.0, 0.2, cell, lambda line: None)
    assert turn == 0.0


@pytest.fixture(scope="module")
def long_box_run(tmp_path_factory):
    """A 22 x 5 x 4 cm box lying flat along y, alone in the pick area: cleared in one attempt, turned in the carry."""
    spec = draw_object("box", 0, length_m=LONG_M, width_m=0.05, height_m=0.04)
    T = Placement(spec, 0.25, 0.0, np.pi / 2, "upright").T_base_object
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, T[:3, :3].reshape(9))
    scene = ClutterScene(None, (ClutterObject(0, spec, "upright", tuple(T[:3, 3]), tuple(q)),))
    run = tmp_path_factory.mktemp("run")
    result = run_clear(scene, ClearOptions(seed=2, max_attempts=1, quiet=True, cell=clearing_cell_path(),
                                           run_dir=str(run)))
    return result, json.loads((run / "attempt-01" / "report.json").read_text()), run


def test_the_long_box_is_carried_turned_and_rests_where_its_turned_middle_should(long_box_run):
    result, report, run = long_box_run
    assert result.successes == 1, report.get("failure_reason")
    assert result.cleared == 1 and result.final[0]["where"] == "place"
    turn = report["grasp_pose"]["place_turn_deg"]
    assert turn != 0.0
    assert "turned" in (run / "log.txt").read_text()
    # the world measures the place error from where the middle should rest, turned with the object
    assert report["outcome"]["place_error_m"] < 0.02
