"""FSR and servo calibration over the real gripper link against the firmware emulator (emu://)."""

import time

import numpy as np
import pytest

from gripsense.calibration.fsr import weight_force_n
from gripsense.calibration.fsr_procedure import LinkCountsSource, run_fsr_calibration
from gripsense.calibration.servo import run_servo_calibration
from gripsense.emulator import actuator
from gripsense.protocol.link import GripperLink


class WeightRig:
    """The calibration rig as the emulator's world: known weights resting on the sensors."""

    vacuum_pa = 0.0

    def __init__(self):
        self.load_n = np.zeros(8)

    def step(self, pulse_us, dt):
        return self.load_n.copy()


class PersonAtTheRig:
    """Answers the procedure's prompts by putting the named weight on the named sensor."""

    def __init__(self, rig):
        self.rig = rig
        self.log = []

    def ask(self, text):
        self.log.append(text)
        ch = int(text.split()[1].rstrip(":"))
        grams = 0.0 if "nothing" in text else float(text.split("put ")[1].split(" g")[0])
        self.rig.load_n[:] = 0.0
        self.rig.load_n[ch] = weight_force_n(grams)
        time.sleep(0.05)  # the weight settles (0.5 s of board time at speed 10)
        return ""

    def say(self, text):
        self.log.append(text)


def _telemetry_mean(link, samples=50):
    while not link.messages.empty():
        link.messages.get_nowait()
    rows = []
    while len(rows) < samples:
        msg = link.messages.get(timeout=5)
        if msg.name == "telemetry":
            rows.append(msg["force_mn"])
    return np.mean(rows, axis=0) / 1000.0


@pytest.mark.timeout(120)
def test_fsr_calibration_through_the_link_makes_the_firmware_read_true_forces():
    rig = WeightRig()
    with GripperLink.open("emu://?time=realtime&speed=10&present=0&seed=3") as link:
        link.port.board.world = rig
        before = [link.fsr_calibration_get(c) for c in range(8)]
        with LinkCountsSource(link) as source:
            cal = run_fsr_calibration(source, PersonAtTheRig(rig), channels=[2, 6],
                                      weights_g=[0, 20, 50, 100, 200, 500, 1000, 1500])
            source.write_tables(cal)
        after = [link.fsr_calibration_get(c) for c in range(8)]
        # Calibrated channels carry their new tables; the others got their own tables back.
        for c in range(8):
            if c in (2, 6):
                assert after[c] == (list(cal.sensors[[2, 6].index(c)].table.adc_counts),
                                    list(cal.sensors[[2, 6].index(c)].table.force_mn))
            else:
                assert after[c] == before[c]
        # A weight that was not among the calibration weights now reads right (the emulated
        # sensors have ±6 % gain spread, noise, hysteresis and drift: 4 % is their budget).
        rig.load_n[:] = 0.0
        time.sleep(0.3)
        rig.load_n[2] = rig.load_n[6] = weight_force_n(300.0)
        time.sleep(0.05)
        forces = _telemetry_mean(link)
    assert forces[2] == pytest.approx(weight_force_n(300.0), rel=0.04)
    assert forces[6] == pytest.approx(weight_force_n(300.0), rel=0.04)


@pytest.mark.timeout(60)
def test_quitting_restores_the_original_tables():
    from gripsense.calibration.fsr_procedure import CalibrationAborted, ScriptedPrompter
    with GripperLink.open("emu://?time=realtime&speed=10&present=0&seed=4") as link:
        before = [link.fsr_calibration_get(c) for c in range(8)]
        with pytest.raises(CalibrationAborted):
            with LinkCountsSource(link) as source:
                run_fsr_calibration(source, ScriptedPrompter(["", "q"]), channels=[0], weights_g=[0, 100, 200])
        assert [link.fsr_calibration_get(c) for c in range(8)] == before


class CaliperPerson:
    """Measures the emulated jaws' gap (truth from the emulator's linkage) after the servo settles."""

    def __init__(self, link):
        self.link = link

    def ask(self, text):
        time.sleep(0.1)
        return f"{actuator.gap_m(self.link.port.world.servo.angle_rad) * 1000:.2f}"

    def say(self, text):
        pass


@pytest.mark.timeout(60)
def test_servo_calibration_through_the_link_matches_the_emulated_linkage():
    with GripperLink.open("emu://?time=realtime&speed=10&present=0&seed=5") as link:
        max_angle = link.config_get("max_servo_angle_cdeg")
        cal = run_servo_calibration(link, CaliperPerson(link), [550, 700, 850, 1000, 1150, 1300, 1450, 1600, 2400],
                                    max_angle_cdeg=max_angle)
    # 2400 µs is beyond the firmware's angle limit: skipped, not clamped into a wrong sample.
    assert [s.pulse_us for s in cal.samples][-1] == 1600
    assert cal.model.gap_kind == "crank" and cal.rms_m < 1e-4
    for p in (600, 900, 1500):
        assert float(cal.model.gap_m(p)) == pytest.approx(actuator.gap_m(actuator.pulse_to_angle_rad(p)), abs=3e-4)
