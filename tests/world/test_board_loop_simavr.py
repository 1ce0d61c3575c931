"""The AVR image in simavr on the MuJoCo world: its servo pulse drives the world's jaws, the
world's ADC counts feed its ADC, 1 ms at a time (`board_loop.WorldAdc` behind
`pipeline.simavr_board.SimavrPort`); and it decides as the Python board does on the same world.

One short scene (the bottle, a 2 cm lift, 0.3 s hold) on each board: about 3 s of simavr and
1 s of the Python board here."""

import numpy as np
import pytest

from gripsense.world.board_loop import CONTACT_THRESHOLD_N, grip_on_link
from gripsense.world.world import CONTACT_N

pytestmark = pytest.mark.hil


@pytest.fixture(scope="module")
def avr():
    return grip_on_link("bottle", seed=0, firmware="simavr")


@pytest.fixture(scope="module")
def python_board(avr):
    # the same world (seed 0), its servo's 20 ms frames in phase with the AVR's Timer1
    return grip_on_link("bottle", seed=0, firmware="emulator", servo_frame_phase_s=avr.servo_frame_phase_s)


def test_the_avr_pulse_moves_the_worlds_jaws_and_the_world_counts_reach_its_adc(avr):
    pulses = [p for p in avr.pulses_us if p is not None]
    assert pulses, "the AVR drove no servo pulse into the world"
    first = next(k for k, p in enumerate(avr.pulses_us) if p is not None)
    assert first >= round(avr.close_world_s * 1000)          # limp until grip_close, as on the bench
    assert max(pulses) - min(pulses) > 300                    # it closed (us of pulse width)
    # the jaws went from open to the bottle's 64 mm under that pulse
    assert avr.gap_open_m > 0.09 and abs(avr.gap_held_m - 0.064) < 0.002
    # the pads meet the bottle in the world: the FSR counts the AVR read rise there
    total = avr.true_forces_n.sum(axis=1)
    touch = int(np.argmax(total > CONTACT_N))
    assert touch > first
    before = avr.fsr_counts[first:touch].sum(axis=1)
    after = avr.fsr_counts[touch:touch + 300].sum(axis=1)
    assert after.max() > before.max() + 200
    # ... and the board saw them: contact reported after the touch, forces in its telemetry
    assert avr.contact and avr.verdict.ok and avr.verdict.lifted
    contact = avr.since_close("contact")[0]
    touch_s = touch / 1000.0 - avr.close_world_s
    assert 0.0 <= contact - touch_s < 0.05
    assert max(avr.grip_n("hold")) > 2.0
    assert avr.states()[-1][1] == "open"


def test_python_board_and_avr_image_decide_alike_on_the_same_world(avr, python_board):
    a, b = avr, python_board
    assert a.contact and b.contact
    assert a.verdict.ok and b.verdict.ok and a.verdict.lifted and b.verdict.lifted
    # the same decisions, in the same order
    assert [e["kind"] for e in a.events] == [e["kind"] for e in b.events]
    # contact within a few ms (the servo frames in phase; the pulse widths differ by the
    # Timer1 rounding and the AVR's grip_close arrives 1-2 ms later over the UART)
    assert abs(a.since_close("contact")[0] - b.since_close("contact")[0]) <= 0.005
    # the holding state: hold after contact at the same time, and through the same compensations
    hold_a = next(t for t, s in a.states() if s == "hold")
    hold_b = next(t for t, s in b.states() if s == "hold")
    assert abs(hold_a - hold_b) <= 0.005
    assert len(a.compensations()) == len(b.compensations()) >= 1
    # the slip detector runs on forces that differ by those few ms: its decisions within two servo frames
    for ta, tb in zip(a.since_close("slip_detected"), b.since_close("slip_detected")):
        assert abs(ta - tb) <= 0.040
    # the grip each one holds at the end of the hold
    assert a.grip_n("hold")[-1] == pytest.approx(b.grip_n("hold")[-1], rel=0.15)
    assert a.gap_held_m == pytest.approx(b.gap_held_m, abs=0.0005)


def test_the_native_c_core_on_the_world_decides_exactly_as_the_python_board():
    """`--firmware native`: the portable C core (the AVR image's own core) on the same pins, its
    servo pulse framed by the world's servo as the Python board's is: the same world, the same
    decisions at the same milliseconds."""
    native = grip_on_link("bottle", seed=0, firmware="native")
    python_board = grip_on_link("bottle", seed=0, firmware="emulator")
    assert native.contact and native.verdict.ok and native.verdict.lifted
    ms = lambda r: [(e["kind"], round((e["t_s"] - r.close_t_s) * 1000)) for e in r.events]  # noqa: E731
    assert ms(native) == ms(python_board)
    states = lambda r: [(round(t * 1000), name) for t, name in r.states()[1:]]  # noqa: E731  (from grip_close on)
    assert states(native) == states(python_board)
    assert native.pulses_us == python_board.pulses_us
