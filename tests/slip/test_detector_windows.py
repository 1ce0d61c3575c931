"""Overlapping detector windows (firmware/BEHAVIOUR.md 3.5): a determinant every max(1, N // 2) r values."""

import pytest

from gripsense.protocol import generated as g
from gripsense.slip.detector import SlipDetector, hop, window_determinant
from gripsense.slip.grip import GripCore

X = [400, 260, 120, 50, 380, 250, 110, 40]
Y = [260, 120, 400, 50, 250, 110, 380, 40]    # the same forces moved across the sensors: r drops


@pytest.mark.parametrize("window", [4, 5, 7, 8, 11, 16, 61, 64])
def test_a_determinant_every_half_window_over_the_last_n_r_values(window):
    det = SlipDetector()
    det.capture(X, window)
    rs, produced = [], []
    for k in range(3 * window + 5):
        y = [a + (k * 7 + i * 3) % 23 for i, a in enumerate(X)]     # small changes: r moves a little
        d = det.update(y)
        rs.append(det.r_q15)
        if d is not None:
            produced.append((k + 1, d))
            assert d == window_determinant(rs[-window:])
    assert [n for n, _ in produced] == list(range(window, 3 * window + 6, hop(window)))
    assert hop(window) == max(1, window // 2)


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
def test_a_step_on_a_window_boundary_is_decided_at_the_next_window_end(window):
    """With windows that did not overlap, a change that fell exactly on a window's first r left every
    window constant (r - r_0 = 0) and was never decided; now the first window ending at or after the
    change straddles it, at most hop - 1 samples later (or the first window, before N r values exist)."""
    for step_at in range(2, 3 * window + 1):   # at 1 every r is Y's: nothing ever changes
        ends = [e for e in range(window, 4 * window) if (e - window) % hop(window) == 0]
        assert _first_slip(step_at, window) == next(e for e in ends if e >= step_at), (window, step_at)
