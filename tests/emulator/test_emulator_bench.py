"""The benchmark's offline detector replay makes the same decisions as the firmware run it replays."""

from gripsense.emulator import bench


def test_offline_replay_matches_the_firmware_decisions():
    labels = set()
    for seed in range(6):
        lift = bench.run_lift(seed)
        labels.add(lift.label)
        firmware = [i for i, kind in lift.events if kind == "slip_detected"]
        offline = bench.detections(bench.r_series(lift), lift.lift_index, bench.DEFAULT_WINDOW, 5000)
        # max_compensations = 0 in the trial: every slip decision starts a 1.5 s hold-off
        kept, until = [], -1
        for i in offline:
            if i >= until:
                kept.append(i)
                until = i + 1500
        assert kept == firmware, seed
    assert {"slipped", "held"} <= labels


def test_compensated_lift_times_the_servo_frame():
    lift = next(l for l in (bench.run_lift(s, compensate=True) for s in range(10)) if l.compensations)
    assert lift.servo_move_delay_ms and all(0 <= d <= 25 for d in lift.servo_move_delay_ms)
