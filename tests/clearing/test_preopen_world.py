"""The MuJoCo world: the jaws come down open to the target's width and the clearance, and let it go at that gap."""

import json

import numpy as np
import pytest

from clutter_testlib import resting

from gripsense.clearing.loop import ClearOptions, run_clear
from gripsense.clearing.scene import ClutterScene, clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.pipeline.gripper import PREOPEN_CLEARANCE_M
from gripsense.pipeline.world_rig import WorldRig


@pytest.fixture(scope="module")
def block_run(tmp_path_factory):
    """One upright wooden block (5 cm square), the jaws only, one attempt; the world's jaw gap as each step starts."""
    run = tmp_path_factory.mktemp("run")
    scene = ClutterScene(None, (resting(0, "wooden_block", 0.25, 0.0),))
    gaps, before_step = {}, WorldRig.before_step

    def record(rig, step, holding):
        gaps.setdefault(step.name, rig.world.jaw_gap_m())
        return before_step(rig, step, holding)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(WorldRig, "before_step", record)
        result = run_clear(scene, ClearOptions(seed=1, mode="jaw", max_attempts=1, quiet=True,
                                               cell=clearing_cell_path(), run_dir=str(run)))
    forces = np.loadtxt(run / "attempt-01" / "forces.csv", delimiter=",", skiprows=1, usecols=range(9))
    return result, json.loads((run / "attempt-01" / "report.json").read_text()), forces, gaps


def test_the_jaws_open_to_the_width_and_the_clearance(block_run):
    _, report, _, gaps = block_run
    pose, jaw = report["grasp_pose"], load_cell(clearing_cell_path()).gripper.jaw()
    assert pose["closing_width_m"] == pytest.approx(0.05, abs=0.006)
    assert pose["closing_width_m"] + 2 * PREOPEN_CLEARANCE_M <= pose["jaw_opening_m"] \
        <= pose["closing_width_m"] + 2 * PREOPEN_CLEARANCE_M + 0.0005
    assert 0 < pose["open_angle_cdeg"]
    # fully open on the way to the waypoint (a tall top may come between the fingers from the side
    # there), narrowed during the pre-grasp move: at the gap (within the servo's errors) coming down
    assert gaps["waypoint"] == pytest.approx(jaw.opening_m, abs=0.002)
    assert gaps["grasp"] == pytest.approx(pose["jaw_opening_m"], abs=0.0015)


def test_the_block_is_let_go_at_its_slot_at_the_narrow_opening(block_run):
    result, report, forces, _ = block_run
    assert result.successes == 1, report.get("failure_reason")
    assert result.final[0]["where"] == "place"
    # let go, not dragged: the world's verdict at rest after the retreat, the block upright on the table at its slot
    assert report["outcome"]["place_error_m"] < 0.01
    assert report["outcome"]["object_z_m"] == pytest.approx(0.05, abs=0.003)     # its middle: 10 cm tall, standing
    assert report["outcome"]["final_tilt_deg"] < 5
    # the pads let go at the release at the place (the board's last one; its clock, as the trace's): nothing
    # on them from 0.2 s on, through the retreat
    released = max(e["t_s"] for e in report["events"] if e["kind"] == "released")
    after = forces[forces[:, 0] >= released + 0.2, 1:].sum(axis=1)
    assert len(after) > 100 and after.max() < load_cell(clearing_cell_path()).thresholds.contact_threshold_n
