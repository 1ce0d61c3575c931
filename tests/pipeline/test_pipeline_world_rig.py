"""`gripsense pick --sim --physics mujoco`: the pick on the MuJoCo world (world_rig.py), end to end."""

import json

import pytest

from gripsense.cli import main
from gripsense.pipeline.pick import PickOptions, run_pick
from gripsense.pipeline.world_rig import PLACE_TOLERANCE_M


def _pick(capsys, *args) -> tuple[int, dict]:
    code = main(["pick", "--sim", "--no-run-dir", "--json", *args])
    return code, json.loads(capsys.readouterr().out)


def test_the_box_is_sealed_carried_and_placed_by_the_cup_with_the_vertical_rigs_report_keys(capsys):
    code, out = _pick(capsys, "--physics", "mujoco", "--object", "box", "--seed", "2")
    assert code == 0, out["failure_reason"]
    assert out["success"] is True and out["tool"] == "vacuum"
    assert [s["name"] for s in out["states"]] == ["initial", "waypoint", "grasp", "lift", "place"]
    assert "vacuum_sealed" in [e["kind"] for e in out["events"]]
    o = out["outcome"]
    assert o["physics"] == "mujoco" and o["world"]["ok"] and o["lifted"] and not o["dropped"] and not o["crushed"]
    # where MuJoCo left the box: on the real table (its base at the drawn table height) at the place position, upright
    table_z = o["bench_errors"]["table_height_error_m"]
    assert abs(o["object_z_m"] - table_z) < 0.002 and o["place_error_m"] < 0.01 and o["final_tilt_deg"] < 2.0
    assert o["slide_m"] < 0.002                   # the cup held it where it sealed
    assert o["bench_errors"]["profile"] == "realistic"
    applied = set(o["bench_errors"]["applied"])
    assert {"hand_eye", "arm_repeatability", "tcp_offset", "fsr_gain"} <= applied
    assert {"table_height", "servo_backlash", "servo_offset", "link_latency"} <= applied
    assert o["bench_errors"]["not_applied"] == []
    code_v, vertical = _pick(capsys, "--physics", "vertical", "--object", "box", "--seed", "2")
    assert code_v == 0 and "physics" not in vertical["outcome"]
    assert set(out) == set(vertical)              # the report's keys are the vertical rig's
    assert set(vertical["outcome"]) <= set(o)     # and every outcome key it reports is there too


def test_the_ball_is_gripped_by_the_jaws_and_placed_on_the_world():
    r = run_pick(PickOptions(sim=True, object="ball", seed=1, quiet=True, physics="mujoco"))
    assert r.success, r.failure_reason
    assert r.tool == "parallel"
    kinds = [e["kind"] for e in r.events]
    assert kinds[0] == "contact" and "lifted" in kinds and "released" in kinds
    o = r.outcome
    assert o["lifted"] and not o["dropped"] and not o["crushed"] and o["world"]["ok"]
    assert o["place_error_m"] < PLACE_TOLERANCE_M
    assert 1.0 < o["peak_normal_force_n"] < 20.0  # squeezed by the servo, under the board's 20 N limit


def test_the_native_c_core_picks_the_ball_on_the_world_as_the_python_board_does():
    """`--firmware native`: the portable C core on the world's pins (after the handshake, as the
    Python board is attached): the same pick, event for event, millisecond for millisecond. The
    ideal profile: the link's latency (drawn by the others) is the Python board's only."""
    opts = dict(sim=True, object="ball", seed=1, quiet=True, physics="mujoco", profile="ideal")
    python_board = run_pick(PickOptions(**opts))
    native = run_pick(PickOptions(**opts, firmware="native"))
    assert native.success, native.failure_reason
    assert [(e["kind"], round(e["t_s"], 3)) for e in native.events] == \
        [(e["kind"], round(e["t_s"], 3)) for e in python_board.events]
    assert native.grasp_pose == python_board.grasp_pose
    for key in ("place_error_m", "peak_normal_force_n", "slide_m", "final_tilt_deg"):
        assert native.outcome[key] == python_board.outcome[key]
    assert native.outcome["bench_errors"]["not_applied"] == ["link_latency"]      # the Python board's link only
    assert python_board.outcome["bench_errors"]["not_applied"] == []


def test_bad_physics_and_contradictory_options_are_one_line_errors(capsys):
    assert main(["pick", "--sim", "--physics", "bullet", "--no-run-dir"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--physics 'bullet' is unknown" in err
    assert main(["pick", "--physics", "mujoco", "--no-run-dir"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert main(["experiment", "--physics", "bullet", "--trials-per-object", "1"]) == 2
    assert "--physics 'bullet' is unknown" in capsys.readouterr().err


def test_the_camera_renders_from_where_the_arms_errors_put_the_flange():
    # the arm reports the commanded pose; the world's flange is off it by the TCP offset and the
    # repeatability draw, and the eye-in-hand camera rides on that flange, not on the belief
    from contextlib import ExitStack

    import numpy as np

    from gripsense.arm.pose import Pose
    from gripsense.config.cell import load_cell
    from gripsense.pipeline.scenario import draw_scenario
    from gripsense.pipeline.world_rig import WorldRig
    cell = load_cell(None)
    for profile, moved in (("harsh", True), ("ideal", False)):
        with ExitStack() as stack:
            rig = WorldRig(cell, draw_scenario("box", 2, profile=profile), stack)
            start = rig.arm.get_pose()
            rig.arm.move_linear(Pose(start.position_m + [0.02, 0.0, -0.03], start.rotation))
            believed = rig.arm.get_flange_pose().as_matrix() @ rig.T_flange_camera
            cam = rig.camera(believed)
            true = rig.world.flange_pose().as_matrix() @ rig.T_flange_camera
            off = float(np.linalg.norm(true[:3, 3] - believed[:3, 3]))
            if moved:
                np.testing.assert_allclose(cam.T_base_camera, true, atol=1e-9)
                assert off > 0.0005            # harsh: the arm's errors are millimetres
            else:
                np.testing.assert_allclose(cam.T_base_camera, believed, atol=0)
