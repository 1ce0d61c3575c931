"""`gripsense pick --sim` end to end: every object, the ablation, faults, and the run folder."""

import json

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


def test_compensation_is_what_lifts_a_heavy_slippery_bottle(capsys):
    with_comp = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True))
    without = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True, compensation=False))
    assert with_comp.success, with_comp.failure_reason
    kinds = [e["kind"] for e in with_comp.events]
    assert "slip_detected" in kinds and "compensation_applied" in kinds
    assert not without.success
    assert "compensation_applied" not in [e["kind"] for e in without.events]


def test_the_force_trace_is_readable_by_slip_analyze(tmp_path, capsys):
    run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True, run_dir=str(tmp_path)))
    capsys.readouterr()
    assert main(["slip", "analyze", str(tmp_path / "forces.csv"), "--json"]) == 0
    analysis = json.loads(capsys.readouterr().out)
    assert analysis["determinants"]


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
    assert main(["pick", "--cell", str(cell), "--no-run-dir", "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "[gripper] needs driver" in out
