"""Where an attempt's arm time goes: the pick's progress lines, stamped with the arm's clock, cut into stages."""

from gripsense.clearing.timing import TimedProgress, format_stages, stage_times

JAW_PICK = [("grip: looks like an open container, force limit 4.5 N", 0.0), ("initial: reached", 0.0),
            ("waypoint: reached", 1.5), ("pre-grasp: reached", 2.0), ("grasp: reached", 4.0),
            ("grasp: contact, holding", 4.6), ("lift: reached", 6.6), ("transfer: reached", 8.1),
            ("place: reached", 12.0), ("retreat: reached", 14.5), ("initial: reached", 16.0), ("placed", 16.0)]


def test_each_stage_is_the_arm_time_up_to_its_own_line():
    s = stage_times(JAW_PICK, 0.0, 16.25)
    assert s == {"waypoint": 1.5, "pre-grasp": 0.5, "grasp": 2.0, "close": 0.6, "lift": 2.0, "transfer": 1.5,
                 "place": 3.9, "retreat": 2.5, "home": 1.5, "other": 0.25}
    assert abs(sum(s.values()) - 16.25) < 1e-9


def test_a_back_out_adds_to_the_stages_it_passes_again():
    marks = [("initial: reached", 10.0), ("waypoint: reached", 11.0), ("pre-grasp: reached", 12.0),
             ("grasp: reached", 13.0), ("grasp: closed without contact", 14.0), ("pre-grasp: reached", 15.0),
             ("initial: reached", 17.0)]
    assert stage_times(marks, 10.0, 17.0) == {"waypoint": 1.0, "pre-grasp": 2.0, "grasp": 1.0, "close": 1.0,
                                              "home": 2.0}


def test_timed_progress_stamps_each_line_with_the_clock_and_the_line_says_the_shares():
    t = [0.0]
    p = TimedProgress(lambda: t[0])
    p("initial: reached")
    t[0] = 3.0
    p("waypoint: reached")
    assert p.marks == [("initial: reached", 0.0), ("waypoint: reached", 3.0)] and p.lines == [m for m, _ in p.marks]
    assert format_stages({"waypoint": 3.0, "home": 1.0}) == "waypoint 3.0 s (75%), home 1.0 s (25%); total 4.0 s"
