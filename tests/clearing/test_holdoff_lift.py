"""A heavy bottle lifted with the clearing cell's short hold-off is compensated during the lift and
carried; with the paper's 1.5 s the hold-off of the compensation at contact covers the whole lift.

The paper ignored slip decisions for 1.5 s after a compensation because its step took about 1 s
to execute; this board's takes 68-75 ms (firmware README). In the clearing benchmark heavy bottles
(0.35-0.55 kg, mu 0.27-0.38) were left on the table: the only compensation before the pads slid up
them was the one at contact."""

import json

import pytest

from clutter_testlib import clearing_cell_with_holdoff, resting
from gripsense.clearing.loop import ClearOptions, run_clear
from gripsense.clearing.scene import ClutterScene
from gripsense.objects import get_object
from gripsense.world.world import with_physics


def _bottle():
    spec = with_physics(get_object("bottle"), mass_kg=0.45, friction_mu=0.28)
    return ClutterScene(None, (resting(0, "bottle", 0.28, 0.01, 1.0, spec=spec),))


def _pick(tmp_path, holdoff_s):
    run = tmp_path / f"run-{holdoff_s}"
    result = run_clear(_bottle(), ClearOptions(seed=22, mode="jaw", max_attempts=1, quiet=True,
                                               cell=clearing_cell_with_holdoff(tmp_path, holdoff_s), run_dir=str(run)))
    report = json.loads((run / "attempt-01" / "report.json").read_text())
    lifted = next(e["t_s"] for e in report["events"] if e["kind"] == "lifted")
    during_lift = [e for e in report["events"] if e["kind"] == "compensation_applied" and lifted < e["t_s"] <= lifted + 1.0]
    return result, during_lift


@pytest.mark.parametrize("holdoff_s", [0.3, 1.5])
def test_the_hold_off_decides_whether_the_lift_is_compensated(tmp_path, holdoff_s):
    result, during_lift = _pick(tmp_path, holdoff_s)
    if holdoff_s == 0.3:
        assert during_lift, "no compensation in the first second of the lift"
        assert result.successes == 1, result.attempt_list[0].failure_reason
    else:
        assert not during_lift          # the contact's compensation (0.3 s before the lift) holds every decision off
