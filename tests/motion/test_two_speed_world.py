"""On the MuJoCo world, the clearing cell's faster lift, set-down and retreat keep the hold (jaws
and cup) and leave the placed object where it was set down (the open fingers stand round it)."""

from importlib import resources

import pytest

from gripsense.pipeline.pick import PickOptions, run_pick

CLEARING = str(resources.files("gripsense").joinpath("data/cell.clearing.toml"))


@pytest.mark.parametrize("obj, tool", [("ball", "parallel"), ("bottle", "parallel"), ("paper_cup", "parallel"),
                                       ("wooden_block", "vacuum")])
def test_a_pick_with_two_speed_steps_holds_and_is_not_knocked_by_the_fast_retreat(obj, tool):
    r = run_pick(PickOptions(sim=True, object=obj, seed=1, quiet=True, physics="mujoco", cell=CLEARING))
    assert r.tool == tool
    steps = {s["name"]: s for s in r.plan}
    assert all(steps[n]["fast_speed_m_s"] == 0.25 for n in ("lift", "place", "retreat"))
    assert r.success, r.failure_reason               # no slip out of the jaws, no leak of the cup's seal
    o = r.outcome
    assert o["world"]["ok"] and not o["world"]["tipped"] and not o["dropped"]
    assert o["slide_m"] < 0.005                       # it did not slide in the tool at the faster lift
    assert o["place_error_m"] < 0.01                  # the fast retreat and the move home left it where it was set
