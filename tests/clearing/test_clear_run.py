"""`gripsense clear --sim` and `gripsense bench clear` end to end on the MuJoCo world (the Python board)."""

import csv
import json

import pytest

from clutter_testlib import resting as _resting

from gripsense.cli import main
from gripsense.clearing.scene import ClutterScene, save_scene


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    """A scene written by hand: a wooden block and a bottle touching, a box apart."""
    scene = ClutterScene(None, (_resting(0, "wooden_block", 0.30, -0.045), _resting(1, "bottle", 0.30, 0.012),
                                _resting(2, "box", 0.245, 0.03, yaw=1.571)))
    return save_scene(scene, tmp_path_factory.mktemp("scene") / "scene.json")


def test_clear_prints_the_issue_keys_and_writes_the_run_folder(scene_file, tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["clear", "--sim", "--scene", str(scene_file), "--seed", "2", "--max-attempts", "3", "--json",
                 "--quiet", "--run-dir", str(run)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("objects", "cleared", "attempts", "successes", "picks_per_hour", "attempts_list"):
        assert key in out
    assert out["objects"] == 3 and 1 <= out["attempts"] <= 3
    assert out["successes"] >= 1, "a three-object scene gets at least one object placed"
    assert out["picks_per_hour"] > 0 and out["arm_time_s"] > 0
    assert len(out["attempts_list"]) == out["attempts"]
    for a in out["attempts_list"]:
        assert a["tool"] in ("parallel", "vacuum") and a["object"]
        assert (a["failure_reason"] is None) == a["success"]
    # what cleared means: as many objects rest in the place area as were placed there
    assert out["cleared"] == sum(f["where"] == "place" for f in out["final"]) >= out["successes"]
    for name in ("summary.csv", "before.png", "after.png", "attempts.png", "report.json"):
        assert (run / name).stat().st_size > 0
    for i in range(1, out["attempts"] + 1):
        assert (run / f"attempt-{i:02d}" / "report.json").exists()
    with open(run / "summary.csv") as fh:
        assert len(list(csv.DictReader(fh))) == out["attempts"]


def test_clear_without_sim_and_with_bad_options_says_one_line(capsys, tmp_path):
    assert main(["clear"]) == 2
    assert "add --sim" in capsys.readouterr().err
    assert main(["clear", "--sim", "--objects", "2", "--no-run-dir"]) == 2
    assert "--objects 2" in capsys.readouterr().err
    assert main(["clear", "--sim", "--scene", str(tmp_path / "none.json"), "--no-run-dir"]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and len(err.strip().splitlines()) == 1


def test_bench_clear_appends_each_scene_and_resumes(tmp_path, capsys):
    out = tmp_path / "bench"
    args = ["bench", "clear", "--scenes", "1", "--objects", "3", "3", "--conditions", "cup_only",
            "--max-attempts", "1", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "cup_only" in text and "picks/hour" in text
    rows = list(csv.DictReader(open(out / "scenes.csv")))
    assert len(rows) == 1 and rows[0]["condition"] == "cup_only" and int(rows[0]["attempts"]) <= 1
    attempts = list(csv.DictReader(open(out / "attempts.csv")))
    assert len(attempts) == int(rows[0]["attempts"]) and all(a["tool"] == "vacuum" for a in attempts)
    assert main(args) == 2                       # an existing table is never overwritten
    assert "--resume" in capsys.readouterr().err
    assert main(args + ["--resume"]) == 0        # nothing left to run: the same single row
    assert len(list(csv.DictReader(open(out / "scenes.csv")))) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cup_only"]["scenes"] == 1
    capsys.readouterr()
    assert main(args + ["--resume", "--json"]) == 0   # --json: the same summary on stdout
    printed = json.loads(capsys.readouterr().out)
    assert printed["conditions"]["cup_only"] == summary["cup_only"]


def test_ctrl_c_keeps_the_attempts_that_finished(scene_file, tmp_path):
    from gripsense.clearing.loop import ClearOptions, run_clear
    from gripsense.clearing.scene import load_scene

    def stop(attempt):
        raise KeyboardInterrupt

    run = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        run_clear(load_scene(scene_file), ClearOptions(seed=2, run_dir=str(run), quiet=True), on_attempt=stop)
    report = json.loads((run / "report.json").read_text())
    assert report["attempts"] == 1 and len(report["attempts_list"]) == 1
    assert "interrupted" in report["stopped_because"]
    assert (run / "attempt-01" / "report.json").exists() and (run / "attempts.png").exists()
