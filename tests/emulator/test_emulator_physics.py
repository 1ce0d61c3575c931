"""The physics model: servo, linkage, sensor chain, and whole grips of the paper's objects in closed loop."""

import math

import numpy as np
import pytest

from gripsense.emulator import actuator, scenarios as sc
from gripsense.emulator.physics import World
from gripsense.emulator.sensors import GAIN_SPREAD, SensorChain, adc_counts, divider_ratio
from gripsense.slip.calibration import FsrCalibration

FAST = {"closing_speed_cdeg_per_s": 6000}


def grip(obj, samples=3500, seed=0, mu=None, mass=None, **config):
    """Close, lift 300 ms after contact (the world lifts 0.1 m), hold; the recorded vector."""
    s = sc.Scenario("t", "", samples, [sc.Step("grip_close", at=0), sc.Step("grip_lift", after="contact", delay=300)],
                    config={**FAST, **config}, object=obj, mu=mu, mass_kg=mass, seed=seed)
    return sc.record(s)


def carried(vector):
    w = vector["physics"]["world_final"]
    return w["lifted"] and not w["dropped"] and w["object_z_m"] > 0.05


def events(vector, kind):
    return [e for e in vector["expected"]["events"] if e["kind"] == kind]


def test_linkage_closes_monotonically_and_inverts():
    angles = np.radians(np.linspace(0, 120, 121))
    gaps = [actuator.gap_m(a) for a in angles]
    assert gaps[0] == pytest.approx(0.100) and gaps[-1] == pytest.approx(0.004, abs=1e-3)
    assert all(b < a for a, b in zip(gaps, gaps[1:]))
    for a in angles[::10]:
        assert actuator.angle_for_gap_rad(actuator.gap_m(a)) == pytest.approx(a, abs=1e-9)


def test_servo_slews_latches_frames_and_stalls():
    s = actuator.Servo(frame_phase_s=0.010)
    s.step(0.001, 0.0)
    assert s.angle_rad == 0.0 and s.target_rad is None          # no pulses yet: limp
    s.command(1500)                                             # 90 degrees
    for _ in range(4):
        s.step(0.001, 0.0)
    assert s.angle_rad == 0.0                                   # waits for the next 20 ms frame
    for _ in range(100):
        s.step(0.001, 0.0)
    assert s.angle_rad <= actuator.NO_LOAD_SPEED_RAD_S * 0.1 + 1e-9
    assert s.angle_rad > math.radians(20)
    stalled = actuator.Servo(angle_rad=math.radians(45), target_rad=math.radians(60))
    stalled.step(0.001, actuator.STALL_TORQUE_NM * 1.01)
    assert stalled.angle_rad == math.radians(45)


def test_default_calibration_inverts_the_nominal_sensor_chain():
    cal = FsrCalibration()
    # the table assumes the proportional law; the FSR's soft turn-on makes it read low below 1 N
    # and the 16 chords of a convex curve read high between knots, most where the knots are sparse
    for force, rel in ((0.5, 0.06), (1.0, 0.03), (2.0, 0.03), (5.0, 0.05), (10.0, 0.05), (20.0, 0.05)):
        adc = adc_counts(divider_ratio(force))
        assert cal.to_mn(adc) / 1000 == pytest.approx(force, rel=rel), force


def test_sensor_chain_is_seeded_and_spread_like_the_datasheet():
    forces = [1.0, 2.0, 0.5, 3.0, 1.5, 2.5, 0.7, 4.0]
    a = SensorChain(seed=7).sample(forces, 0.0, 0.001)
    b = SensorChain(seed=7).sample(forces, 0.0, 0.001)
    c = SensorChain(seed=8).sample(forces, 0.0, 0.001)
    assert a == b and a != c
    gains = [ch.gain for ch in SensorChain(seed=7).channels]
    assert all(abs(gv - 1.0) <= GAIN_SPREAD for gv in gains) and len(set(gains)) == 8
    ideal = SensorChain(ideal=True).sample(forces, -100000.0, 0.001)
    assert ideal[:8] == [adc_counts(divider_ratio(f)) for f in forces]
    assert ideal[8] == 102                                      # 0.5 V at -100 kPa


def test_hysteresis_reads_high_while_unloading():
    chain = SensorChain(seed=1)
    ch = chain.channels[0]
    up = ch.reading_n(2.0, 0.001)
    for _ in range(50):
        ch.reading_n(6.0, 0.001)
    down = ch.reading_n(2.0, 0.001)
    assert down > up * 1.05


def test_world_is_deterministic_for_a_seed():
    def run(seed):
        w = World("ball", seed=seed)
        return [tuple(w.step(1400)) for _ in range(800)]
    assert run(3) == run(3)


def test_heavy_slippery_bottle_drops_without_compensation_and_is_held_with_it():
    heavy = {"obj": "bottle", "mu": 0.3, "mass": 0.35}
    for seed in (1, 2):
        without = grip(**heavy, seed=seed, max_compensations=0)
        assert not carried(without)
        assert events(without, "slip_detected")                 # the detector saw it, but could not act
        with_comp = grip(**heavy, seed=seed)
        assert carried(with_comp)
        assert events(with_comp, "compensation_applied")


def test_paper_cup_is_never_crushed_under_the_force_limit():
    # hold-off 0 makes every compensation transient re-trigger: the worst case for the cup
    worst = {"holdoff_after_compensation_ms": 0, "max_compensations": 50}
    unprotected = grip("paper_cup", seed=1, **worst)
    assert unprotected["physics"]["world_final"]["crushed"]     # so the limit below is what saves it
    for seed in (1, 2, 3):
        v = grip("paper_cup", seed=seed, max_grip_force_mn=3000, **worst)
        assert not v["physics"]["world_final"]["crushed"]
        assert v["physics"]["world_final"]["peak_normal_force_n"] < 4.0
        assert carried(v)


@pytest.mark.parametrize("obj", ["box", "wooden_block"])
def test_box_and_block_hold_easily(obj):
    for seed in (0, 2):
        v = grip(obj, seed=seed)
        assert carried(v)
        assert v["physics"]["world_final"]["slide_m"] < 0.003
        assert v["expected"]["final"]["compensations"] <= 1


def test_lift_off_changes_the_readings():
    """The transient the ignore-after-lift rule exists for: determinants jump when the table lets go."""
    v = grip("box", seed=1, samples=1600)
    lift = events(v, "lifted")[0]["t"]
    dets = v["expected"]["determinants"]
    quiet = max(d for t, d in dets if lift - 250 < t < lift)
    after = max(d for t, d in dets if lift < t <= lift + 3 * 16)
    assert after > 3 * quiet


def test_vacuum_seals_on_a_flat_face_and_leaks_on_a_curved_one():
    for obj, sealed in (("box", True), ("ball", False)):
        w = World(obj, seed=0)
        w.set_vacuum(True, cup_on_face=True)
        for _ in range(600):
            w.step(None)
        assert (w.vacuum_pa <= -60000) == sealed, obj
        w.set_vacuum(False)
        for _ in range(400):
            w.step(None)
        assert w.vacuum_pa > -2000
