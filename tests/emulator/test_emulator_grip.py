"""The reference grip state machine: closing, contact, the ignore-after-lift rule, hold-off, every limit, commands."""

import pytest

from gripsense.protocol import generated as g
from gripsense.slip.grip import GripCore, pressure_pa, pulse_us

DEFAULT_WINDOW = g.CONFIG_PARAMS["correlation_window"].default

K = g.EventKind
BASE = [540, 360, 180, 90, 510, 330, 168, 72]


def held(t):
    return BASE + [512]


def shifted(t, start):
    """BASE until `start`, then the pattern rotates across each jaw's sensors every 64 samples."""
    if t < start:
        return held(t)
    phase = ((t - start) % 64) / 64
    return [int(BASE[i] * (1 - phase) + BASE[(i + 1) % 4 + 4 * (i // 4)] * phase) for i in range(8)] + [512]


def run(core, adc, samples, commands=None):
    """Step `samples` samples; commands maps t -> list of names; returns all events."""
    events = []
    for _ in range(samples):
        t = core.t
        for name in (commands or {}).get(t, []):
            core.note_host_frame()
            assert core.handle(name, {}).name == "ack", name
        events.extend(core.step(adc(t)).events)
    return events


def kinds(events):
    return [e.kind for e in events]


def gripping_core(**config):
    core = GripCore()
    core.config.update(config)
    assert core.handle("grip_close", {}).name == "ack"
    events = run(core, held, 1)
    assert kinds(events) == [K.BOOT, K.CONTACT]
    assert core.state == g.GripState.HOLDING
    return core


def test_closing_ramps_at_the_configured_speed_until_contact():
    core = GripCore()
    core.config["closing_speed_cdeg_per_s"] = 2500
    core.handle("grip_close", {})
    angles = [core.step([0] * 8 + [512]).servo_cdeg for _ in range(4)]
    assert angles == [2, 5, 7, 10]          # 2.5 cdeg per sample, floor of the 1/1000 accumulator
    cal = core.calibration[0]
    assert cal.to_mn(193) < 400 <= cal.to_mn(194)
    res = core.step([0, 0, 193, 0, 0, 0, 194, 0, 512])
    assert [(e.kind, e.detail, e.value) for e in res.events] == [(K.CONTACT, 6, cal.to_mn(194))]
    assert core.state == g.GripState.HOLDING and res.servo_cdeg == 10


def test_no_contact_limit_at_max_angle():
    core = GripCore()
    core.config.update(max_servo_angle_cdeg=100, closing_speed_cdeg_per_s=36000)
    core.handle("grip_close", {})
    events = run(core, lambda t: [0] * 8 + [512], 10)
    lim = [e for e in events if e.kind == K.LIMIT_REACHED]
    assert [(e.detail, e.value) for e in lim] == [(g.Limit.NO_CONTACT, 100)]
    assert core.state == g.GripState.OPEN and core.angle == 100


def test_slip_is_detected_and_compensated_once_per_holdoff():
    core = gripping_core(holdoff_after_compensation_ms=300)
    events = run(core, lambda t: shifted(t, 100), 600)
    slips = [e for e in events if e.kind == K.SLIP_DETECTED]
    comps = [e for e in events if e.kind == K.COMPENSATION_APPLIED]
    assert len(comps) >= 2 and len(slips) == len(comps)
    assert all(b.t - a.t >= 300 for a, b in zip(slips, slips[1:]))   # hold-off between decisions
    assert [c.detail for c in comps] == list(range(1, len(comps) + 1))
    assert comps[0].value == core.config["open_angle_cdeg"] + core.config["compensation_step_cdeg"]


def test_ignore_after_lift_blinds_that_many_windows_of_samples():
    def lifted_run(ignore):
        core = gripping_core(ignore_after_lift=ignore, holdoff_after_compensation_ms=10000)
        run(core, held, 200)                        # a quiet hold
        t_lift = core.t
        core.note_host_frame()
        assert core.handle("grip_lift", {}).name == "ack"
        dets, slips = [], []
        for _ in range(400):
            res = core.step(shifted(core.t, t_lift))
            if res.determinant is not None:
                dets.append((res.t, res.determinant))
            slips += [e.t for e in res.events if e.kind == K.SLIP_DETECTED]
        return dets, slips, t_lift

    dets, _, t_lift = lifted_run(0)
    threshold = 5000
    assert sum(d > threshold for _, d in dets) >= 5      # the shifting pattern keeps triggering
    for ignore in (0, 1, 3, 7):
        d_k, slips, _ = lifted_run(ignore)
        assert d_k == dets                                # ignoring changes decisions, not determinants
        # blind for ignore x N r values, the span of that many non-overlapping windows
        expected = next(t for t, d in dets if t >= t_lift + ignore * DEFAULT_WINDOW and d > threshold)
        assert slips[:1] == [expected]


def test_holdoff_ignores_determinants_for_its_duration():
    for holdoff in (0, 100, 500):
        core = gripping_core(holdoff_after_compensation_ms=holdoff, max_compensations=50)
        events = run(core, lambda t: shifted(t, 50), 1500)
        slips = [e.t for e in events if e.kind == K.SLIP_DETECTED]
        gaps = [b - a for a, b in zip(slips, slips[1:])]
        assert gaps and min(gaps) >= max(holdoff, 1)
        ramp = 500 // 10                                 # a 5 deg step at 10 cdeg per sample
        assert min(gaps) < max(holdoff, ramp) + 2 * 16 + 1  # the next window after hold-off and ramp


def test_max_compensations_limit():
    core = gripping_core(max_compensations=2, holdoff_after_compensation_ms=50)
    events = run(core, lambda t: shifted(t, 50), 1500)
    assert len([e for e in events if e.kind == K.COMPENSATION_APPLIED]) == 2
    limits = [e for e in events if e.kind == K.LIMIT_REACHED]
    assert limits and all(e.detail == g.Limit.MAX_COMPENSATIONS and e.value == 2 for e in limits)


def test_max_servo_angle_is_never_exceeded():
    core = gripping_core(max_servo_angle_cdeg=700, holdoff_after_compensation_ms=50, max_compensations=50)
    angles = []
    for _ in range(1500):
        res = core.step(shifted(core.t, 50))
        angles.append(res.servo_cdeg)
    assert max(angles) == 700
    core2 = gripping_core(max_servo_angle_cdeg=700, holdoff_after_compensation_ms=50, max_compensations=50)
    events = run(core2, lambda t: shifted(t, 50), 1500)
    assert any(e.kind == K.LIMIT_REACHED and e.detail == g.Limit.MAX_SERVO_ANGLE and e.value == 700 for e in events)


def test_max_grip_force_stops_the_compensation_ramp():
    core = GripCore()
    held_sum = sum(c.to_mn(a) for c, a in zip(core.calibration, BASE))
    core.config.update(max_grip_force_mn=held_sum + 1500, holdoff_after_compensation_ms=2000)
    core.handle("grip_close", {})
    run(core, held, 1)
    angle0 = core.angle

    def squeezed(t):
        # closed loop: every cdeg the ramp adds squeezes the object a little more
        gain = 1.0 + (core.angle - angle0) / 1500
        return [min(1022, int(a * gain)) for a in shifted(t, 30)[:8]] + [512]
    events = run(core, squeezed, 400)
    comp = next(e for e in events if e.kind == K.COMPENSATION_APPLIED)
    limit = next(e for e in events if e.kind == K.LIMIT_REACHED)
    assert limit.detail == g.Limit.MAX_GRIP_FORCE and limit.t > comp.t
    assert core.config["max_grip_force_mn"] <= limit.value < core.config["max_grip_force_mn"] + 600
    assert angle0 < core.angle < comp.value            # stopped part-way through the step


def test_saturated_sensor_faults_and_keeps_the_servo():
    core = gripping_core()
    run(core, held, 50)
    angle = core.angle
    res = core.step([0, 0, 1023, 0, 0, 0, 0, 0, 512])
    assert [(e.kind, e.detail, e.value) for e in res.events] == [(K.FAULT, g.FaultCode.SENSOR_SATURATED, 2)]
    assert core.state == g.GripState.FAULT and res.servo_cdeg == angle
    assert core.handle("grip_close", {}).fields["status"] == g.Status.BAD_STATE
    assert core.handle("grip_open", {}).name == "ack" and core.state == g.GripState.OPENING


def test_commands_refused_in_the_wrong_state():
    core = GripCore()
    assert core.handle("grip_lift", {}).fields == {"status": g.Status.BAD_STATE, "detail": int(g.GripState.OPEN)}
    core.handle("grip_close", {})
    assert core.handle("servo_raw", {"pulse_us": 1500}).fields["status"] == g.Status.BAD_STATE
    assert core.handle("grip_close", {}).fields["status"] == g.Status.BAD_STATE
    assert core.handle("grip_hold", {}).name == "ack" and core.state == g.GripState.OPEN


def test_config_set_validates_and_keeps_the_old_value():
    core = GripCore()
    pid = g.ConfigParam.TELEMETRY_RATE_HZ
    assert core.handle("config_set", {"param": pid, "value": 300}).fields["status"] == g.Status.BAD_VALUE
    assert core.handle("config_set", {"param": pid, "value": 1001}).fields["status"] == g.Status.BAD_VALUE
    assert core.config["telemetry_rate_hz"] == 100
    assert core.handle("config_set", {"param": pid, "value": 250}).name == "ack"
    assert core.handle("config_get", {"param": pid}).fields["value"] == 250
    assert core.handle("config_set", {"param": 77, "value": 1}).fields == {"status": g.Status.UNKNOWN_PARAM, "detail": 77}
    core.handle("config_reset", {})
    assert core.config["telemetry_rate_hz"] == 100


def test_telemetry_at_the_configured_rate():
    core = GripCore()
    core.config["telemetry_rate_hz"] = 250
    frames = [core.step([0] * 8 + [512]).telemetry for _ in range(20)]
    assert [i for i, f in enumerate(frames) if f] == [0, 4, 8, 12, 16]
    assert frames[0]["servo_angle_cdeg"] == -1 and frames[0]["state"] == g.GripState.OPEN


def test_servo_raw_and_pulse_mapping():
    core = GripCore()
    assert core.handle("servo_raw", {"pulse_us": 2500}).name == "ack"
    assert core.angle == core.config["max_servo_angle_cdeg"]      # clamped to the limit
    assert core.handle("servo_raw", {"pulse_us": 499}).fields["status"] == g.Status.BAD_VALUE
    assert pulse_us(0) == 500 and pulse_us(18000) == 2500 and pulse_us(500) == 556


def test_host_lost_once_per_silence():
    core = gripping_core(host_timeout_ms=100)
    events = run(core, held, 400)
    assert [e.t for e in events if e.kind == K.HOST_LOST] == [100]
    core.note_host_frame()
    events = run(core, held, 150)
    assert len([e for e in events if e.kind == K.HOST_LOST]) == 1


@pytest.mark.parametrize("adc,pa", [(102, -100000), (512, -50000), (922, 0)])
def test_pressure_conversion(adc, pa):
    assert abs(pressure_pa(adc)[0] - pa) <= 250


def test_a_shorted_sensor_never_stops_a_release():
    core = gripping_core()
    shorted = [1023] + BASE[1:] + [512]
    core.step(shorted)
    assert core.state == g.GripState.FAULT
    assert core.handle("grip_open", {}).name == "ack"
    for _ in range(500):
        core.step(shorted)
    assert core.state == g.GripState.OPEN and core.angle == core.config["open_angle_cdeg"]
    assert core.handle("grip_close", {}).name == "ack"
    assert [e.kind for e in core.step(shorted).events] == [K.FAULT]
