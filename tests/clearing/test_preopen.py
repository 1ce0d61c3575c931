"""The jaws open only as wide as the target needs (issue 16): the gap, its servo angle, the sweep and the place outline at it."""

from types import SimpleNamespace

import numpy as np
import pytest

from test_choose_place import _block, _down

from gripsense.calibration.servo import ServoModel, ServoSample, fit_servo
from gripsense.clearing.choose import BLOCKING_POINTS, Candidate, jaw_tries
from gripsense.clearing.place import fingers_outline
from gripsense.emulator import actuator
from gripsense.errors import InputError
from gripsense.grasp.fit import JawGeometry
from gripsense.pipeline.gripper import PREOPEN_CLEARANCE_M, jaw_opening_m, open_angle_cdeg, servo_model

JAW = JawGeometry()                     # 100 mm opening
CAP_CDEG = 12000                        # the board's default max_servo_angle_cdeg


def _gap_at(model, cdeg: int) -> float:
    return float(model.gap_at_angle_m(cdeg / 100.0))


def test_the_opening_is_the_width_and_the_clearance_on_each_side_capped_at_the_full_opening():
    assert PREOPEN_CLEARANCE_M == pytest.approx(0.008)
    assert jaw_opening_m(0.040, JAW) == pytest.approx(0.056)
    assert jaw_opening_m(0.0, JAW) == pytest.approx(0.016)          # a sliver still passes between clear pads
    assert jaw_opening_m(0.095, JAW) == pytest.approx(0.100)        # never past the full opening
    for w in np.linspace(0.0, 0.09, 19):
        assert w < jaw_opening_m(w, JAW) <= JAW.opening_m


@pytest.mark.parametrize("width", [0.0, 0.012, 0.04, 0.065, 0.09])
def test_the_angle_sent_opens_at_least_to_the_gap_never_past_the_full_opening(width):
    model = ServoModel()
    gap = jaw_opening_m(width, JAW)
    angle = open_angle_cdeg(model, gap, CAP_CDEG)
    assert 0 <= angle < CAP_CDEG                                    # below the cap: no config conflict
    assert gap <= _gap_at(model, angle) < gap + 0.0002             # rounded to the open side, by < 0.2 mm
    assert _gap_at(model, angle) > width                            # never closes on the target coming down


def test_the_nominal_model_is_the_worlds_linkage():
    model = ServoModel()
    for deg in (0.0, 20.0, 60.0, 110.0):
        assert float(model.gap_at_angle_m(deg)) == pytest.approx(actuator.gap_m(np.radians(deg)), abs=1e-9)


def test_a_full_opening_is_angle_zero_and_a_gap_the_cap_cannot_reach_stays_just_below_the_cap():
    model = ServoModel()
    assert open_angle_cdeg(model, 0.100, CAP_CDEG) == 0
    assert open_angle_cdeg(model, 0.150, CAP_CDEG) == 0              # wider than the jaws make: the full opening
    assert open_angle_cdeg(model, 0.010, 6000) == 5999               # the cap (60 deg) leaves a wider gap


def test_a_servo_calibration_gives_the_angle():
    # a unit whose gap closes along a straight line, 0.5 mm per degree from 90 mm
    samples = [ServoSample(500.0 + 100.0 * k, 0.090 - 0.0005 * 9.0 * k) for k in range(8)]
    model = fit_servo(samples).model
    assert model.gap_kind == "linear"
    angle = open_angle_cdeg(model, 0.050, CAP_CDEG)
    assert angle == pytest.approx((0.090 - 0.050) / 0.0005 * 100, abs=2)


def test_servo_model_calibration_file_else_nominal_in_the_simulation_else_none(tmp_path):
    none = SimpleNamespace(calibration=SimpleNamespace(servo=None))
    assert servo_model(none, simulated=True) == ServoModel()
    assert servo_model(none, simulated=False) is None                 # the bench keeps its own open angle
    samples = [ServoSample(500.0 + 100.0 * k, 0.090 - 0.0005 * 9.0 * k) for k in range(8)]
    path = fit_servo(samples).write(tmp_path / "servo.json")
    given = SimpleNamespace(calibration=SimpleNamespace(servo=path))
    assert servo_model(given, simulated=False).gap_kind == "linear"
    missing = SimpleNamespace(calibration=SimpleNamespace(servo=tmp_path / "none.json"))
    with pytest.raises(InputError, match="calibrate servo"):
        servo_model(missing, simulated=True)


def test_the_narrow_opening_frees_a_turn_the_full_opening_blocked():
    # a 4 cm cube with a neighbour 1.5 cm off each side across the jaws: the open fingers' backs
    # reach 6 cm out fully open, 3.8 cm at the width and the clearance (2.8 + 1 cm of finger)
    target = _block((0.3, 0.0, 0.03), (0.02, 0.02, 0.03))
    cand = Candidate(1, np.zeros((2, 2), bool), target, 0.06, np.array([0.3, 0.0]))
    p = SimpleNamespace(grasp=_down(0.3, 0.0, 0.03))
    neighbours = np.vstack([_block((0.3, s * 0.045, 0.03), (0.012, 0.006, 0.02)) for s in (1, -1)])
    full = jaw_tries(p, cand, neighbours, JAW, failed_yaws=[])
    narrow = jaw_tries(p, cand, neighbours, JAW, failed_yaws=[], narrow=True)
    assert full[0].turn_deg == 0.0 and full[0].blocked >= BLOCKING_POINTS
    assert narrow[0].turn_deg == 0.0 and narrow[0].blocked == 0


def test_the_place_outline_of_the_fingers_shrinks_with_the_opening():
    g = _down(0.2, 0.2, 0.03)
    full, narrow = fingers_outline(g, JAW), fingers_outline(g, JAW, jaw_opening_m(0.03, JAW))
    half_y = lambda cells: float(np.max(np.abs(cells[:, 1] - 0.0)))   # closing along base y at yaw 0
    assert half_y(full) == pytest.approx(JAW.opening_m / 2 + 0.010, abs=0.005)
    assert half_y(narrow) == pytest.approx(0.030 / 2 + PREOPEN_CLEARANCE_M + 0.010, abs=0.005)
    assert len(narrow) < len(full)
