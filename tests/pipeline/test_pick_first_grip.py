"""The first close stops at the cell's first grip threshold for objects that do not look like open
containers ([gripper] first_grip_threshold_n); a cup stops at the paper's contact threshold."""

import pytest

from gripsense.config.cell import example_cell_text
from gripsense.pipeline.pick import PickOptions, run_pick


def _cell(tmp_path, first_n: float) -> str:
    path = tmp_path / "firm.toml"
    text = example_cell_text()
    assert "first_grip_threshold_n = 0.4" in text
    path.write_text(text.replace("first_grip_threshold_n = 0.4", f"first_grip_threshold_n = {first_n}"))
    return str(path)


def _contact_mn(result) -> int:
    return next(e["value"] for e in result.events if e["kind"] == "contact")


@pytest.mark.parametrize("first_n", [0.4, 3.0])
def test_the_first_close_of_a_bottle_stops_at_the_first_grip_threshold(tmp_path, first_n):
    r = run_pick(PickOptions(sim=True, object="bottle", seed=5, quiet=True, cell=_cell(tmp_path, first_n)))
    assert r.success, r.failure_reason
    assert r.grasp_pose["contact_threshold_n"] == first_n
    # the board's contact event carries the sensor force that ended the close: at or past the threshold
    assert _contact_mn(r) >= first_n * 1000
    assert (_contact_mn(r) >= 3000) == (first_n == 3.0)     # the paper's close stops well short of 3 N


def test_a_cup_keeps_the_papers_contact_threshold_under_a_firm_first_grip(tmp_path):
    r = run_pick(PickOptions(sim=True, object="paper_cup", seed=1, quiet=True, cell=_cell(tmp_path, 3.0)))
    assert r.success, r.failure_reason
    assert r.grasp_pose["max_grip_force_n"] == pytest.approx(4.5)
    assert r.grasp_pose["contact_threshold_n"] == pytest.approx(0.4)
    assert _contact_mn(r) < 3000
    assert not r.outcome.get("crushed"), r.outcome


def test_a_first_grip_the_servo_cannot_reach_falls_back_to_the_contact_threshold(tmp_path):
    # the catalogue bottle's round side never puts 4.9 N on one sensor before the servo stalls: the
    # board would close on with neither contact nor a limit, and the host would call it a fault
    r = run_pick(PickOptions(sim=True, object="bottle", seed=1, quiet=True, cell=_cell(tmp_path, 4.9)))
    assert r.success, r.failure_reason
    assert r.grasp_pose["first_grip_fallbacks"] == 1
    assert 400 <= _contact_mn(r) < 4900
