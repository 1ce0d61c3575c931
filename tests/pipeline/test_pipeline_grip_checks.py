"""The host's checks on the grip (issue 12): whether the object left the jaws while carrying, from
the board's telemetry alone, and the re-grip when one jaw is unloaded after contact."""

from gripsense.pipeline.rig import EmulatorBoard
from gripsense.pipeline.gripper import LOST_S, GripperSession, left_the_jaws
from gripsense.protocol.link import GripperLink
from gripsense.protocol.units import TelemetrySample

THRESHOLD_N = 0.4


def _samples(force_at, t0=0.0, t1=3.0, dt=0.005):
    out, t = [], t0
    while t < t1:
        f = force_at(t)
        out.append((t, TelemetrySample(t, (f / 8,) * 8, 0.0, 0.0, "holding", 0.5, 0.0)))
        t = round(t + dt, 6)
    return out


def test_a_grip_that_dips_for_single_samples_while_slipping_is_not_lost():
    # the paper's Fig. 11: the pads slide, the summed force flickers under 0.4 N, the board catches it
    flicker = _samples(lambda t: 0.1 if int(round(t / 0.005)) % 7 == 0 else 2.0)
    assert not left_the_jaws(flicker, 0.0, 3.0, THRESHOLD_N)


def test_nothing_between_the_jaws_for_the_lost_time_or_at_the_end_is_lost():
    gap = _samples(lambda t: 0.0 if 1.0 <= t < 1.0 + LOST_S + 0.02 else 2.0)
    assert left_the_jaws(gap, 0.0, 3.0, THRESHOLD_N)
    short = _samples(lambda t: 0.0 if 1.0 <= t < 1.0 + LOST_S - 0.05 else 2.0)
    assert not left_the_jaws(short, 0.0, 3.0, THRESHOLD_N)
    gone = _samples(lambda t: 2.0 if t < 2.9 else 0.0)           # it fell in the last 0.1 s
    assert left_the_jaws(gone, 0.0, 3.0, THRESHOLD_N)


def test_the_lifts_transient_and_what_follows_the_release_do_not_count():
    after_lift = _samples(lambda t: 0.0 if t < 0.19 else 2.0)
    assert not left_the_jaws(after_lift, 0.0, 3.0, THRESHOLD_N)
    released = _samples(lambda t: 2.0 if t < 2.5 else 0.0)
    assert not left_the_jaws(released, 0.0, 2.5, THRESHOLD_N)


def _stepped(link):
    """The board's stepped time as the pick's clock."""
    board = EmulatorBoard(link.port)

    class Clock:
        t = 0.0

        def now(self):
            return self.t

        def wait(self, s):
            self.t += s
            board.advance(s)
            link.heartbeat()              # answered after every frame queued before it (SimClock.sync)
    return Clock()


def test_a_close_on_nothing_from_fully_open_is_no_contact_not_a_board_fault():
    # the default board closes 120 deg at 30 deg/s: 4 s to the limit, which a fixed 4 s wait for an
    # event called a dead servo supply (bench scene 0 of issue 16 ended there, "a hardware fault")
    with GripperLink.open("emu://?object=bottle&present=0&seed=3&autolift=0") as link:
        session = GripperSession(link, _stepped(link))
        assert session.close_timeout_s() > 4.0
        assert session.close_until_contact() is False
        session.close()


def test_a_centred_bottle_loads_both_jaws_and_needs_no_regrip():
    # the emulated board's bottle, met by both pads at once (the one-pad case is the MuJoCo
    # world's: tests/world/test_compliance.py)
    with GripperLink.open("emu://?object=bottle&seed=3&autolift=0") as link:
        session = GripperSession(link, _stepped(link))
        assert session.close_until_contact()
        assert session.regrips == 0
        assert session.both_jaws_loaded()
        session.close()


def _firm_close(link, threshold_mn: int, limit_mn: int) -> tuple[GripperSession, bool]:
    session = GripperSession(link, _stepped(link))
    link.config_set("max_grip_force_mn", limit_mn)
    session.firm_close(threshold_mn)
    return session, session.close_until_contact()


def test_a_firm_close_whose_summed_force_reaches_the_limit_first_holds_there():
    # CLOSING (b): the eight sensors' sum reached max_grip_force_mn before one read the threshold;
    # the board holds. The host waited for a contact event that never came and called it a fault
    # (seed 1's clearing table 4: a drawn box, eight sensors at 2.6 N, 20.6 N summed)
    with GripperLink.open("emu://?object=box&seed=3&autolift=0") as link:
        session, held = _firm_close(link, 1900, 2000)
        kinds = session.kinds()
        assert held and "contact" not in kinds and "limit_reached" in kinds
        assert session.state() == "holding" and session.firm_fallbacks == 0
        session.close()


def test_a_firm_close_the_servo_cannot_reach_falls_back_to_the_contact_threshold():
    # the emulator's cup yields: no sensor passes 2.3 N, and without the fallback the board closes
    # on with neither contact nor a limit (the pick never asks a cup for a firm grip; the session
    # is tested on what it is given)
    with GripperLink.open("emu://?object=paper_cup&seed=3&autolift=0") as link:
        session, held = _firm_close(link, 4900, 80000)
        assert held and session.firm_fallbacks == 1
        contact = next(e for e in session.events if e["kind"] == "contact")
        assert 400 <= contact["value"] < 4900
        assert link.config_get("contact_threshold_mn") == 400
        session.close()
