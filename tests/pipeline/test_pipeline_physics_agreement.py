"""The vertical model (emulator/physics.py) against the MuJoCo world where both apply (issue 12):
the paper's five objects upright on the table, the ideal bench (the vertical model has no bench
errors), the same scenario. Both worlds must reach the same verdict with the same tool, the board
must make the same decisions on both (contact, then the lift for the jaws; the seal for the cup),
and neither may find damage or a drop. This is what keeps `--physics vertical` as a fast
reference; where the two disagree the MuJoCo world is the one that judges (README)."""

import pytest

from gripsense.pipeline.pick import PickOptions, run_pick

CASES = [("ball", 1), ("bottle", 3), ("paper_cup", 1), ("box", 2), ("wooden_block", 1)]


def _run(name, seed, physics):
    return run_pick(PickOptions(sim=True, object=name, seed=seed, quiet=True, physics=physics, profile="ideal"))


@pytest.mark.parametrize("name,seed", CASES)
def test_the_vertical_model_agrees_with_the_mujoco_world_on_upright_catalogue_objects(name, seed):
    vertical, world = _run(name, seed, "vertical"), _run(name, seed, "mujoco")
    assert vertical.tool == world.tool
    assert vertical.success == world.success, (vertical.failure_reason, world.failure_reason)
    assert world.success, world.failure_reason
    for r in (vertical, world):
        kinds = [e["kind"] for e in r.events]
        if r.tool == "parallel":
            assert kinds[0] == "contact" and "lifted" in kinds and "released" in kinds
        else:                             # sealed, and no leak before the place (the release vents it)
            placed_t = next(st["t_s"] for st in r.states if st["name"] == "place")
            assert "vacuum_sealed" in kinds
            assert not [e for e in r.events if e["kind"] == "vacuum_leak" and e["t_s"] < placed_t]
        assert not r.outcome["dropped"] and not r.outcome["crushed"]
    # the grasp both worlds were given comes from their own cameras' frames: within a few mm
    gv, gw = vertical.grasp_pose["position_m"], world.grasp_pose["position_m"]
    assert max(abs(a - b) for a, b in zip(gv, gw)) < 0.01
