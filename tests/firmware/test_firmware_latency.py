"""Slip to servo latency on the AVR image in simavr, closed loop with the bottle physics (issue 14 §4):
a compensation's first new width starts a new servo frame at once instead of waiting for the 50 Hz one."""

import pytest

from gripsense.firmware_sim.bench import MG995_US_PER_MS, _pick, _reached_ms, slip_latency

MIN_FRAME_MS = 4.0      # BEHAVIOUR.md section 6: a restarted frame is never shorter


@pytest.mark.hil
@pytest.mark.parametrize("seed", [12, 13])
def test_the_compensation_pulse_starts_within_a_short_frame_of_the_detection(seed):
    """With 50 Hz frames only, seed 13's wider pulse rose 15 ms after the detection (the frame's phase):
    it must not wait for the next regular frame, and no frame may be shorter than 4 ms."""
    run = _pick(seed, 2000, 3500)
    lat = slip_latency(run, seed)
    assert lat is not None, "the jerk caused no slip the detector caught"
    assert lat.pulse_ms - lat.detection_ms <= MIN_FRAME_MS + 1.0   # + one sample of detection timing
    rises = [t for t, _ in run.pulse_rises_ms]
    assert min(b - a for a, b in zip(rises, rises[1:])) >= MIN_FRAME_MS


def test_the_servo_model_slews_at_the_datasheet_speed():
    # 50 us of pulse at 0.20 s per 60 deg (3.33 us per ms): 15 ms after the wider pulse rose
    assert _reached_ms([(0.0, 1100.0), (20.0, 1150.0)], 1100.0, 1150.0) == pytest.approx(20 + 49.5 / MG995_US_PER_MS)
    # a servo already there is there at the pulse that commands it
    assert _reached_ms([(3.0, 1150.0)], 1150.0, 1150.0) == 3.0


def test_bench_refuses_a_slip_count_below_one_in_one_line(capsys):
    from gripsense.cli import main
    assert main(["bench", "firmware", "--slips", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--slips 0" in err and "at least 1" in err and "\n" not in err


def test_a_pulse_restarted_inside_the_detecting_millisecond_is_the_new_pulse():
    # Seed 25 of the benchmark: the slip is stamped at 3152 ms and the restarted frame rises at
    # 3151.53 ms, inside the millisecond the detecting sample ran in. It is the compensation's pulse,
    # not the width before it (counted so, the latency read one whole frame too long).
    from gripsense.firmware_sim.bench import slip_latency
    from gripsense.firmware_sim.closed_loop import PickRun
    run = PickRun(jerk_ms=3142, slide_onsets_ms=[3142], event_times=[(3152, "slip_detected")],
                  events=[(3151, "slip_detected", 0, 9000)], telemetry=[(3141, 3140)],
                  pulse_rises_ms=[(3112.18, 1104.1), (3132.18, 1104.0), (3151.53, 1105.1), (3171.53, 1126.9)])
    lat = slip_latency(run, 25)
    assert lat.pulse_ms == pytest.approx(9.53, abs=0.01)


def test_the_detection_is_the_firmware_sample_not_the_events_arrival():
    # Seed 30 of the benchmark after the windows began to overlap: sample 3151 decided (run ms 3151,
    # telemetry of sample t arrives at t + 1), its frame restart rose at 3151.81 ms, but the event came
    # in behind a telemetry frame at 3153 ms. Timed from the arrival the restarted pulse read as the
    # width before the compensation and the latency as 25.8 ms, one frame too long.
    from gripsense.firmware_sim.closed_loop import PickRun
    run = PickRun(jerk_ms=3145, slide_onsets_ms=[3146], event_times=[(3153, "slip_detected")],
                  events=[(3151, "slip_detected", 0, 23475)], telemetry=[(3141, 3140), (3152, 3150)],
                  pulse_rises_ms=[(3112.21, 1109.0), (3132.21, 1108.937), (3151.81, 1110.0), (3171.81, 1132.0)])
    lat = slip_latency(run, 30)
    assert lat.detection_ms == 6
    assert lat.pulse_ms == pytest.approx(5.81, abs=0.01)
