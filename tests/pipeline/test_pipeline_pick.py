"""`gripsense pick --sim` end to end: every object, the ablation, faults, and the run folder."""

import json

import numpy as np

import pytest

from gripsense.cli import main
from gripsense.pipeline.pick import PickOptions, run_pick

EXPECTED_TOOL = {"ball": "parallel", "bottle": "parallel", "paper_cup": "parallel",
                 "box": "vacuum", "wooden_block": "vacuum"}


@pytest.mark.parametrize("name", list(EXPECTED_TOOL))
def test_pick_sim_places_each_object_with_the_right_tool(name, tmp_path, capsys):
    code = main(["pick", "--sim", "--object", name, "--seed", "2", "--json", "--run-dir", str(tmp_path / "run")])
    out = json.loads(capsys.readouterr().out)
    assert code == 0, out["failure_reason"]
    assert out["success"] is True and out["object"] == name and out["tool"] == EXPECTED_TOOL[name]
    assert [s["name"] for s in out["states"]] == ["initial", "waypoint", "grasp", "lift", "place"]
    kinds = [e["kind"] for e in out["events"]]
    if out["tool"] == "vacuum":
        assert "vacuum_sealed" in kinds and out["vacuum"]["suitable"] and out["vacuum"]["diameter_m"] >= 0.034
    else:
        assert kinds[0] == "contact" and "lifted" in kinds and "released" in kinds
        assert not out["outcome"]["dropped"] and not out["outcome"]["crushed"]
    assert len(out["grasp_pose"]["quaternion_wxyz"]) == 4 and len(out["grasp_pose"]["position_m"]) == 3
    assert {"capture", "mask", "point_cloud", "vacuum_decision", "plan", "execute", "total"} <= set(out["timings_s"])
    run = tmp_path / "run"
    assert {p.name for p in run.iterdir()} >= {"report.json", "forces.csv", "pressure.csv", "mask.png",
                                               "cloud.png", "forces.png", "log.txt"}
    assert json.loads((run / "report.json").read_text())["success"] is True
    assert out["held_at_set_down"] is True


def test_compensation_is_what_lifts_a_heavy_slippery_bottle(capsys):
    with_comp = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True))
    without = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True, compensation=False))
    assert with_comp.success, with_comp.failure_reason
    kinds = [e["kind"] for e in with_comp.events]
    assert "slip_detected" in kinds and "compensation_applied" in kinds
    assert not without.success
    assert "compensation_applied" not in [e["kind"] for e in without.events]
    assert with_comp.held_at_set_down is True
    assert without.held_at_set_down is False, "lost before the set-down: it does not lie at the place"


def test_the_force_trace_is_readable_by_slip_analyze(tmp_path, capsys):
    result = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True, run_dir=str(tmp_path)))
    capsys.readouterr()
    assert main(["slip", "analyze", str(tmp_path / "forces.csv"), "--json"]) == 0
    analysis = json.loads(capsys.readouterr().out)
    assert analysis["determinants"]
    # Only the grip is scored (nothing after the release), and the board's first slip is found
    # at the telemetry's rate, a few samples later than the board saw it at 1 kHz.
    released = next(e["t_s"] for e in result.events if e["kind"] == "released")
    found = [s["t_s"] for s in analysis["slip_events"]]
    assert all(t < released for t in found), (released, found)
    board = [e["t_s"] for e in result.events if e["kind"] == "slip_detected"]
    assert board and any(0 <= t - board[0] <= 0.1 for t in found), (board, found)


def test_a_board_that_goes_away_while_holding_stops_the_arm_and_keeps_the_grip():
    seen = {}

    def unplug_after_lift(rig):
        def watch(msg):
            if msg.name == "event" and int(msg["kind"]) == 9 and "done" not in seen:   # lifted
                seen["done"] = True
                rig.link.port.close()
        rig.link.subscribe(watch)
        seen["rig"] = rig

    r = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True), on_rig=unplug_after_lift)
    assert not r.success
    assert "unplugged" in r.failure_reason or "closed" in r.failure_reason
    names = [s["name"] for s in r.states]
    assert "place" not in names
    assert "released" not in [e["kind"] for e in r.events]
    commands = [c for c, _ in seen["rig"].arm.commands]
    assert commands[-1] == "stop"          # the arm was stopped, and nothing moved after the fault


def test_bad_object_and_bad_options_are_one_line_errors(capsys):
    assert main(["pick", "--sim", "--object", "teapot", "--no-run-dir"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown object 'teapot'" in err
    assert main(["pick", "--firmware", "simavr", "--no-run-dir"]) == 2
    assert "--firmware chooses the simulated firmware" in capsys.readouterr().err


def test_bench_pick_without_a_gripper_port_says_what_to_configure(tmp_path, capsys):
    from gripsense.config.cell import example_cell_text
    cell = tmp_path / "cell.toml"
    cell.write_text(example_cell_text())
    # A configuration error, found before anything starts (pipeline/preflight.py): exit 2.
    assert main(["pick", "--cell", str(cell), "--no-run-dir", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "[gripper] needs driver" in err and err.count("\n") == 1


def _wide_cell(tmp_path):
    """The example cell with a pick area reaching beyond what the camera sees from the initial pose."""
    from gripsense.config.cell import example_cell_text
    cell = tmp_path / "wide.toml"
    cell.write_text(example_cell_text().replace("x_m = [0.22, 0.33]", "x_m = [0.10, 0.45]")
                    .replace("y_m = [-0.09, 0.09]", "y_m = [-0.25, 0.25]"))
    return str(cell)


def _at(name, x_m, y_m):
    import dataclasses
    from gripsense.pipeline.scenario import draw_scenario
    return dataclasses.replace(draw_scenario(name, 1, randomise_physics=False), x_m=x_m, y_m=y_m, yaw_rad=0.0)


@pytest.mark.parametrize("name, x_m, tool", [("box", 0.14, "vacuum"), ("ball", 0.12, "parallel")])
def test_a_target_partly_out_of_view_is_seen_again_and_picked(name, x_m, tool, tmp_path):
    # From the initial pose the camera sees x from 0.09 to 0.46 m on the table (less at the
    # object's top): the object's near part is out of view.
    r = run_pick(PickOptions(sim=True, object=name, seed=1, cell=_wide_cell(tmp_path), quiet=True, randomise=False),
                 scenario=_at(name, x_m, 0.0))
    assert r.success, r.failure_reason
    assert r.tool == tool
    first, last = r.captures[0], r.captures[-1]
    assert first["cut_by_edge"] and not last["cut_by_edge"] and 2 <= len(r.captures) <= 3
    assert last["mask_px"] > 1.1 * first["mask_px"]
    moved = np.subtract(last["camera_position_m"], first["camera_position_m"])
    assert moved[0] < -0.08 and moved[2] == pytest.approx(0.0, abs=1e-6)       # towards the robot, same height
    assert np.hypot(r.grasp_pose["position_m"][0] - x_m, r.grasp_pose["position_m"][1]) < 0.01
    if tool == "vacuum":
        assert r.vacuum["diameter_m"] > 0.08                                     # the whole 9 cm top
    assert r.timings_s["recapture"] > 0


def test_a_cut_target_the_camera_cannot_reach_over_fails_with_the_reason(tmp_path):
    seen = {}
    r = run_pick(PickOptions(sim=True, object="box", seed=1, cell=_wide_cell(tmp_path), quiet=True, randomise=False),
                 on_rig=lambda rig: seen.update(rig=rig), scenario=_at("box", 0.43, 0.0))
    assert not [c for c, _ in seen["rig"].arm.commands if c.startswith("move")]     # refused before moving
    assert not r.success and r.tool is None
    assert "cut by the image edge" in r.failure_reason and "workspace" in r.failure_reason
    assert len(r.captures) == 1 and r.captures[0]["cut_by_edge"]
    assert [s["name"] for s in r.states] == ["initial"]


def test_a_target_in_view_is_captured_once():
    r = run_pick(PickOptions(sim=True, object="box", seed=2, quiet=True))
    assert r.success and len(r.captures) == 1 and not r.captures[0]["cut_by_edge"]
    assert "recapture" not in r.timings_s


def test_a_cut_target_is_seen_from_part_of_the_way_when_the_whole_slide_is_out_of_reach():
    # family seed 42: a 28 cm bottle lying near the pick area's edge; the camera cannot slide the
    # 127 mm over its hidden end (the arm's reach) but half of it brings the whole bottle in view
    r = run_pick(PickOptions(sim=True, object="family", seed=42, quiet=True))
    first, last = r.captures[0], r.captures[-1]
    assert first["cut_by_edge"] and not last["cut_by_edge"] and len(r.captures) == 2
    moved = float(np.linalg.norm(np.subtract(last["camera_position_m"], first["camera_position_m"])))
    assert 0.05 < moved < 0.10                       # 50 % of the 127 mm asked for
    assert r.tool == "parallel" and r.grasp_pose is not None


def test_ctrl_c_during_a_pick_writes_the_run_folder_with_the_reason(tmp_path):
    # a real SIGINT once the rig is up (before the capture): the arm is stopped, the run folder
    # holds what the pick had, and the interrupt still reaches the caller (exit 130 in the CLI)
    import json
    import signal
    run = tmp_path / "run"
    # Python's own Ctrl-C handler, whatever this process inherited: a shell starts a background job
    # (`cmd &`) with SIGINT ignored, and then the signal never becomes a KeyboardInterrupt
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    with pytest.raises(KeyboardInterrupt):
        try:
            run_pick(PickOptions(sim=True, object="box", seed=2, quiet=True, run_dir=str(run)),
                     on_rig=lambda rig: signal.raise_signal(signal.SIGINT))
        finally:
            signal.signal(signal.SIGINT, previous)
    report = json.loads((run / "report.json").read_text())
    assert report["success"] is False and "interrupted" in report["failure_reason"]
    assert report["outcome"]["scenario"]["object"] == "box"
