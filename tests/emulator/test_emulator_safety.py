"""Safety properties of the reference firmware on arbitrary inputs: limits hold, a grip is never let go by itself."""

from hypothesis import given, settings, strategies as st

from gripsense.protocol import generated as g
from gripsense.slip.grip import GripCore

COMMANDS = ["grip_close", "grip_lift", "grip_hold", "heartbeat", "config_reset", "grip_open"]
adc_row = st.lists(st.integers(0, 1023), min_size=9, max_size=9)


@settings(max_examples=150)
@given(rows=st.lists(st.tuples(adc_row, st.integers(1, 40)), min_size=1, max_size=12),
       commands=st.lists(st.tuples(st.integers(0, 400), st.sampled_from(COMMANDS)), max_size=8),
       max_angle=st.integers(0, 18000), step=st.integers(50, 2000), window=st.integers(4, 64),
       threshold=st.integers(1, 100000), holdoff=st.integers(0, 300), max_comp=st.integers(0, 5))
def test_limits_hold_and_the_grip_is_never_released_unasked(rows, commands, max_angle, step, window,
                                                            threshold, holdoff, max_comp):
    core = GripCore()
    core.config.update(max_servo_angle_cdeg=max_angle, compensation_step_cdeg=step, correlation_window=window,
                       slip_threshold_micro=threshold, holdoff_after_compensation_ms=holdoff,
                       max_compensations=max_comp, closing_speed_cdeg_per_s=36000)
    adc = [row for row, n in rows for _ in range(n)]
    by_t = {}
    for t, name in commands:
        by_t.setdefault(t, []).append(name)
    indices = [e.index for e in core.take_events()]
    last_angle = None
    for t in range(min(len(adc) * 3, 400)):
        opened = False
        for name in by_t.get(t, []):
            reply = core.handle(name, {})
            assert reply.name in ("ack", "nak")
            opened |= name == "grip_open"
            if name == "config_reset":
                core.config.update(max_servo_angle_cdeg=max_angle, max_compensations=max_comp)   # keep the limits under test
        state_before = core.state
        res = core.step(adc[t % len(adc)])
        indices += [e.index for e in res.events]
        angle = res.servo_cdeg
        if angle is not None:
            assert 0 <= angle <= max(max_angle, core.config["open_angle_cdeg"])
            if last_angle is not None and not opened and state_before != g.GripState.OPENING \
                    and core.state != g.GripState.OPENING:
                # only opening moves the jaws apart, apart from the force-limit back-off of a step
                backoff = any(e.kind == g.EventKind.LIMIT_REACHED and e.detail == g.Limit.MAX_GRIP_FORCE
                              for e in res.events)
                assert angle >= last_angle or backoff
        assert core.compensations <= max_comp
        last_angle = angle
    assert indices == list(range(len(indices)))
