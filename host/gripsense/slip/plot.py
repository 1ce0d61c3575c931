"""A figure like the paper's Fig. 11: sensor forces, slip determinant against the threshold, compensations."""

from __future__ import annotations

from pathlib import Path

from gripsense.errors import InputError
from gripsense.slip.analyze import Analysis, Trace


def plot_trace(trace: Trace, analysis: Analysis, out: str | Path, title: str = "") -> Path:
    """Write the figure to `out` (PNG, SVG or PDF by suffix) and return its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    if out.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise InputError(f"plot file {out} must end in .png, .svg or .pdf")
    fig, (ax_f, ax_d) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t = trace.t_s
    for ch in range(8):
        ax_f.plot(t, [row[ch] for row in trace.forces_n], lw=0.8, label=f"f{ch}" + (" (left)" if ch < 4 else " (right)"))
    ax_f.set_ylabel("sensor force (N)")
    ax_f.legend(ncol=4, fontsize=7, loc="upper left")
    intervals = _intervals(trace, "compensating")
    for a, b in intervals:
        for ax in (ax_f, ax_d):
            ax.axvspan(a, b, color="tab:orange", alpha=0.15, lw=0)
    lift = [t[i] for i, p in enumerate(trace.phase or []) if p == "lift"]
    for x in lift:
        for ax in (ax_f, ax_d):
            ax.axvline(x, color="k", ls=":", lw=1)
    kept = [d for d in analysis.determinants if not d["ignored"]]
    ignored = [d for d in analysis.determinants if d["ignored"]]
    ax_d.plot([d["t_s"] for d in kept], [d["determinant"] for d in kept], ".", ms=3, label="determinant")
    ax_d.plot([d["t_s"] for d in ignored], [d["determinant"] for d in ignored], "x", ms=3, color="0.6",
              label="ignored (lift / hold-off)")
    ax_d.axhline(analysis.threshold, color="tab:red", lw=1, label=f"threshold {analysis.threshold:g}")
    for s in analysis.slip_events:
        ax_d.axvline(s["t_s"], color="tab:red", alpha=0.4, lw=1)
    ax_d.set_yscale("symlog", linthresh=analysis.threshold / 5)
    ax_d.set_ylim(bottom=0.0)
    ax_d.set_ylabel("|FFT bin 1| of r")
    ax_d.set_xlabel("time (s)")
    ax_d.legend(fontsize=7, loc="upper left")
    fig.suptitle(title or f"slip detection: {len(analysis.slip_events)} slip events, window {analysis.window}")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _intervals(trace: Trace, phase: str) -> list[tuple[float, float]]:
    out, start = [], None
    for i, p in enumerate(trace.phase or []):
        if p == phase and start is None:
            start = trace.t_s[i]
        elif p != phase and start is not None:
            out.append((start, trace.t_s[i]))
            start = None
    if start is not None:
        out.append((start, trace.t_s[-1]))
    return out
