"""The MuJoCo world: a jaw grasp off-centre by a perception error holds the object by one pad; the re-grip moves the open jaws over it.

The one-pad grip comes from the paper's first grip (the close stops at the first sensor at 0.4 N),
so these trials run the clearing cell with `first_grip_threshold_n = 0.4`; its own 3 N close goes on
until the second pad bears on the block too, and needs no re-grip (the last test)."""

import json
from dataclasses import replace

import pytest

from clutter_testlib import clearing_cell_with_holdoff, resting

from gripsense.clearing import choose as ch
from gripsense.clearing.loop import ClearOptions, run_clear
from gripsense.clearing.scene import ClutterScene, clearing_cell_path
from gripsense.pipeline import pick

OFFSET_M = 0.007           # along the closing axis: within the realistic profile's errors (about 6 mm RSS, 8 mm at the tail)


def _clear_off_centre(tmp_path, monkeypatch, cell=None):
    """One upright wooden block, the jaws only, the chosen grasp moved OFFSET_M along its closing axis."""
    real = ch.choose

    def off_centre(*args, **kwargs):
        choice = real(*args, **kwargs)
        g = choice.perception.grasp
        moved = g.translated(OFFSET_M * g.axis(1))
        info = dict(choice.perception.grasp_info, position_m=moved.position_m.tolist())
        return replace(choice, perception=replace(choice.perception, grasp=moved, grasp_info=info))

    monkeypatch.setattr(ch, "choose", off_centre)
    scene = ClutterScene(None, (resting(0, "wooden_block", 0.25, 0.0),))
    result = run_clear(scene, ClearOptions(seed=1, mode="jaw", max_attempts=1, quiet=True, profile="ideal",
                                           cell=cell or clearing_cell_path(), run_dir=str(tmp_path)))
    return result, (tmp_path / "attempt-01" / "log.txt").read_text()


def test_an_off_centre_grasp_is_gripped_again_over_the_object_and_held(tmp_path, monkeypatch):
    (tmp_path / "run").mkdir()
    result, log = _clear_off_centre(tmp_path / "run", monkeypatch, clearing_cell_with_holdoff(tmp_path, 0.3, 0.4))
    assert "one jaw loaded; moving the open jaws" in log
    assert result.successes == 1, result.attempt_list[0].failure_reason


@pytest.mark.parametrize("holdoff_s", [1.5, 0.3])
def test_without_the_move_the_same_grasp_holds_the_block_by_one_pad(tmp_path, monkeypatch, holdoff_s):
    """The control: the re-grip at the same place meets the block the same way. Under the paper's
    1.5 s compensation hold-off that grip is lost in the lift; under the clearing cell's 0.3 s the
    compensations during the lift hold even the one-pad grip (`test_holdoff_lift.py`)."""
    monkeypatch.setattr(pick, "_recentre", lambda rig, cell, p, progress: None)
    (tmp_path / "run").mkdir()
    result, log = _clear_off_centre(tmp_path / "run", monkeypatch, clearing_cell_with_holdoff(tmp_path, holdoff_s, 0.4))
    assert "one jaw loaded" not in log
    assert result.successes == (1 if holdoff_s == 0.3 else 0), result.attempt_list[0].failure_reason


def test_the_firm_first_grip_loads_both_pads_of_the_off_centre_grasp_without_a_re_grip(tmp_path, monkeypatch):
    result, log = _clear_off_centre(tmp_path, monkeypatch)
    report = json.loads((tmp_path / "attempt-01" / "report.json").read_text())
    assert "one jaw loaded" not in log and report["regrips"] == 0
    assert report["grasp_pose"]["contact_threshold_n"] == 3.0
    assert result.successes == 1, result.attempt_list[0].failure_reason
