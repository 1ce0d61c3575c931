"""The detector's sliding bin 1 (firmware/BEHAVIOUR.md 3.5): a determinant at every r value over the last N."""

import pytest

from gripsense.protocol import generated as g
from gripsense.slip.detector import SlipDetector, window_determinant
from gripsense.slip.grip import GripCore

X = [400, 260, 120, 50, 380, 250, 110, 40]
Y = [260, 120, 400, 50, 250, 110, 380, 40]    # the same forces moved across the sensors: r drops


def _wobble(k: int) -> list[int]:
    """Small changes of X: r moves a little, differently at every sample."""
    return [a + (k * 7 + i * 3) % 23 + (k * k) % 11 for i, a in enumerate(X)]


def _run(window: int, samples: int):
    det = SlipDetector()
    det.capture(X, window)
    rs, produced = [], []
    for k in range(samples):
        d = det.update(_wobble(k))
        rs.append(det.r_q15)
        produced.append(d)
    return rs, produced


@pytest.mark.parametrize("window", [4, 5, 7, 8, 11, 16, 41, 61, 64])
def test_a_determinant_at_every_r_value_equal_to_the_direct_sum_over_the_last_n(window):
    """The sliding sums (add the new r's terms, subtract those N r values old) never drift: at every r
    they equal the O(N) sum over the last N with the absolute index's twiddles."""
    samples = 4 * window + 9
    rs, produced = _run(window, samples)
    assert all(d is None for d in produced[:window - 1])
    for k in range(window - 1, samples):
        start = k + 1 - window
        assert produced[k] == window_determinant(rs[start:k + 1], start=start, r_ref=rs[0]), (window, k)


@pytest.mark.parametrize("window", [4, 8, 16, 32, 64])
def test_sliding_sums_stay_within_rounding_of_the_per_window_dft(window):
    """Against the detector before hop 1 (bin 1 of r - the window's oldest r, twiddles from the window's
    start): in real arithmetic the same magnitude; in Q15 each term rounds differently and the table's
    twiddles are not an exact rotation, so they may differ by a few units of the last place (one unit of
    |bin 1| is 61 / N millionths)."""
    rs, produced = _run(window, 6 * window)
    diffs = [abs(produced[k] - window_determinant(rs[k + 1 - window:k + 1])) for k in range(window - 1, len(rs))]
    assert max(diffs) <= 61 * (window // 2 + 2) // window + 1, diffs


def _first_slip(step_at: int, window: int, samples: int = 200) -> int | None:
    """Sample of the first slip when the pattern jumps from X to Y at r value `step_at` (1 = first)."""
    core = GripCore()
    core.config.update(correlation_window=window)
    core.handle("grip_close", {})
    core.step(X + [512])                            # contact: X is the reference
    assert core.state == g.GripState.HOLDING
    for n in range(1, samples):
        res = core.step((Y if n >= step_at else X) + [512])
        if any(e.kind == g.EventKind.SLIP_DETECTED for e in res.events):
            return n
    return None


@pytest.mark.parametrize("window", [4, 8, 16])
def test_a_step_is_decided_at_the_r_value_it_happens(window):
    """A determinant at every r value: a change is decided on its own r value (or at the first
    determinant, N r values after the capture); half-window hops waited up to N / 2 - 1 more."""
    for step_at in range(2, 3 * window + 1):   # at 1 every r is Y's: nothing ever changes
        assert _first_slip(step_at, window) == max(step_at, window), (window, step_at)
