"""A heavy, slippery bottle is carried on the clearing cell's firm first grip ([gripper]
first_grip_threshold_n = 3 N) and lost on the paper's 0.4 N one, lying and upright.

0.5 kg at friction 0.27 needs about 18 N summed over the eight sensors: from the paper's light
first grip the compensation steps came too late, and the bottle stayed on the table or fell from
the lift (seed 1's clearing tables: 15 of 39 failed attempts were such bottles, drawn bottles and
cylinders). The firm close starts the lift from a grip near the servo's stall."""

from pathlib import Path

import pytest

from clutter_testlib import resting
from gripsense.clearing.loop import ClearOptions, run_clear
from gripsense.clearing.scene import ClutterScene, clearing_cell_path
from gripsense.objects import get_object
from gripsense.world.world import with_physics


def _cell(tmp_path, first_n: float) -> str:
    text = Path(clearing_cell_path()).read_text()
    assert "first_grip_threshold_n = 3.0" in text
    path = tmp_path / f"cell-{first_n}.toml"
    path.write_text(text.replace("first_grip_threshold_n = 3.0", f"first_grip_threshold_n = {first_n}"))
    return str(path)


@pytest.mark.parametrize("rest, yaw", [("lying", 0.3), ("upright", 0.0)])
def test_the_firm_first_grip_carries_a_heavy_slippery_bottle_the_papers_loses(tmp_path, rest, yaw):
    spec = with_physics(get_object("bottle"), mass_kg=0.5, friction_mu=0.27)
    scene = ClutterScene(None, (resting(0, "bottle", 0.28, 0.01, yaw, rest=rest, spec=spec),))
    outcome = {}
    for first_n in (0.4, 3.0):
        r = run_clear(scene, ClearOptions(seed=22, mode="jaw", max_attempts=1, quiet=True, cell=_cell(tmp_path, first_n)))
        assert r.attempts == 1
        outcome[first_n] = (r.successes, r.attempt_list[0].failure_reason or "")
    assert outcome[3.0] == (1, ""), outcome
    assert outcome[0.4][0] == 0 and ("never left the table" in outcome[0.4][1] or "slipped out" in outcome[0.4][1]), outcome
    assert r.crushed == 0
