"""The jaws are not sent to a target so low that their pads stop above its middle (a pen lying on the table)."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from clutter_testlib import resting
from gripsense.arm.pose import Pose
from gripsense.clearing.choose import pads_above_middle
from gripsense.clearing.loop import ClearOptions, run_clear
from gripsense.clearing.scene import ClutterScene, clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.family import draw_object


def _jaw_option(z, adjustments=("tips_above_table",), tilt_deg=0.0):
    grasp = Pose(np.array([0.25, 0.0, z]), Rotation.from_euler("x", 180.0 + tilt_deg, degrees=True))
    return SimpleNamespace(grasp=grasp, grasp_info={"adjustments": list(adjustments)})


def _lying_cylinder(diameter_m, top_z_m, length_m=0.14, yaw=0.6, n=1500, seed=0):
    """What the camera sees of a cylinder lying along `yaw`: its upper half, read with its top at `top_z_m`."""
    rng = np.random.default_rng(seed)
    along = rng.uniform(-length_m / 2, length_m / 2, n)
    angle = rng.uniform(0.0, np.pi, n)                            # the upper half of the section
    across = diameter_m / 2 * np.cos(angle)
    z = top_z_m - diameter_m / 2 * (1 - np.sin(angle))
    c, s = np.cos(yaw), np.sin(yaw)
    return np.c_[0.25 + along * c - across * s, along * s + across * c, z]


def _seen(diameter_m, top_z_m):
    return SimpleNamespace(top_z_m=top_z_m, cloud=_lying_cylinder(diameter_m, top_z_m))


def test_pads_held_above_a_low_objects_middle_by_the_table_are_refused_and_others_are_not():
    jaw = load_cell(clearing_cell_path()).gripper.jaw()
    tips_up = jaw.tip_clearance_m + jaw.tip_below_tcp_m          # the TCP's lowest: 28 mm
    pen = _seen(0.009, 0.009)                                      # 9 mm across, lying: middle 4.5 mm
    thick = _seen(0.015, 0.015)                                    # its middle 7.5 mm, the pads' edge 6 mm
    assert pads_above_middle(_jaw_option(tips_up), pen, jaw)
    assert not pads_above_middle(_jaw_option(tips_up), thick, jaw)
    assert not pads_above_middle(_jaw_option(tips_up, adjustments=()), pen, jaw), \
        "pads the position rule put where it wanted are not held up by the table"
    assert not pads_above_middle(_jaw_option(tips_up, adjustments=("at_equator",)), pen, jaw)


def test_a_thin_pen_read_high_by_the_bench_is_refused_by_its_width():
    """The realistic bench moves the cloud's heights by up to 5 mm, not its widths: seed 1's 9.3 mm
    pen read its top at 15 mm (middle 7.5 mm, above the pads' 6 mm edge) and its jaw grasps were let
    through (never left the table). Its width says it is 9 mm tall at most."""
    jaw = load_cell(clearing_cell_path()).gripper.jaw()
    tips_up = jaw.tip_clearance_m + jaw.tip_below_tcp_m
    assert pads_above_middle(_jaw_option(tips_up), _seen(0.0093, 0.015), jaw)
    assert not pads_above_middle(_jaw_option(tips_up), _seen(0.015, 0.020), jaw), "a thick pen read high is tried"
    assert not pads_above_middle(_jaw_option(tips_up), _seen(0.015, 0.013), jaw), "nor one read a little low"


@pytest.mark.parametrize("mode", ["both", "jaw"])
def test_a_thin_pen_alone_on_the_table_is_passed_over_not_pushed(mode, tmp_path):
    """In issue 16's trial runs every jaw grasp of a thin pen failed (never left the table) and pushed it;
    the cup's 3.4 cm circle fits on none. Nothing moves: the run says why and stops."""
    pen = draw_object("pen", 3, radius_m=0.0045, height_m=0.14)
    result = run_clear(ClutterScene(None, (resting(0, pen.name, 0.25, 0.0, 0.4, "lying", spec=pen),)),
                       ClearOptions(seed=1, mode=mode, max_attempts=2, quiet=True, cell=clearing_cell_path(),
                                    run_dir=str(tmp_path)))
    assert result.attempts == 0
    assert result.stopped_because.startswith("none of the 1 objects left can be tried")
    assert "too low for the jaws" in (tmp_path / "log.txt").read_text()
    assert result.final[0]["where"] == "pick"
