"""Plots of calibration results: FSR fits and firmware tables, hand-eye residuals per method, servo gap curve."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path: str | Path) -> Path:
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_fsr(calibration, path: str | Path) -> Path:
    """One panel per sensor: samples, both fitted models, and the firmware table (force against counts)."""
    from gripsense.slip.calibration import adc_to_mn
    plt = _plt()
    n = len(calibration.sensors)
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax, s in zip(axes.flat, calibration.sensors):
        counts = np.arange(0, s.table.adc_counts[-1] + 1)
        g = calibration.divider.conductance_s(counts)
        for name, fit in s.fits.items():
            ax.plot(counts, fit.model.force_n(g), lw=1.5 if name == s.chosen else 0.8,
                    label=f"{name}{' (chosen)' if name == s.chosen else ''}, RMS {fit.rms_n * 1000:.0f} mN")
        table = [adc_to_mn(s.table.adc_counts, s.table.force_mn, int(c)) / 1000 for c in counts]
        ax.plot(counts, table, "k:", lw=1, label="firmware table")
        ax.plot(s.table.adc_counts, np.array(s.table.force_mn) / 1000, "k|", ms=8)
        f, c = zip(*s.samples)
        ax.plot(c, f, "o", color="tab:red", ms=4, label="weights")
        ax.set_title(f"sensor {s.channel}")
        ax.set_xlabel("ADC counts")
        ax.set_ylabel("force (N)")
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    return _save(plt, fig, path)


def plot_hand_eye(result, path: str | Path) -> Path:
    """Board spread (mm, deg) of every hand-eye method; the chosen one highlighted."""
    plt = _plt()
    names = list(result.methods)
    mm = [result.methods[k].residual_mm for k in names]
    deg = [result.methods[k].residual_deg for k in names]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.2))
    colours = ["tab:green" if k == result.method else "tab:blue" for k in names]
    a.bar(names, mm, color=colours)
    a.set_ylabel("board corner spread (mm)")
    b.bar(names, deg, color=colours)
    b.set_ylabel("board rotation spread (deg)")
    for ax in (a, b):
        ax.tick_params(axis="x", rotation=30, labelsize=8)
    fig.suptitle(f"hand-eye: {result.captures_used} captures, chosen {result.method}")
    return _save(plt, fig, path)


def plot_servo(calibration, path: str | Path) -> Path:
    """Jaw gap against pulse width: measurements and the fitted model."""
    plt = _plt()
    pulses = np.array([s.pulse_us for s in calibration.samples])
    gaps = np.array([s.gap_m for s in calibration.samples])
    p = np.linspace(pulses.min(), pulses.max(), 200)
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(p, calibration.model.gap_m(p) * 1000, label=f"{calibration.model.gap_kind} model, "
            f"RMS {calibration.rms_m * 1000:.2f} mm")
    ax.plot(pulses, gaps * 1000, "o", color="tab:red", ms=4, label="measured")
    ax.set_xlabel("pulse width (µs)")
    ax.set_ylabel("jaw gap (mm)")
    ax.legend(fontsize=8)
    return _save(plt, fig, path)
