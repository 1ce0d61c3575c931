"""Run the reference slip detector over a recorded force trace (CSV `t_s,f0_n,...,f7_n[,phase]`).

The trace is replayed sample by sample exactly as the firmware would see it: forces rounded to
whole mN, X = the first `hold` row (or the first row when there is no phase column), a `lift`
row blinds the detector for ignore_after_lift x correlation_window samples, and every slip decision starts the hold-off, counted in
samples of the trace's own median period. With a phase column only the grip is scored: the
rows from the first `hold` until the board opens again (`opening`/`open`, or `fault`); what
follows the release, forces near zero, is no slip of anything held.
"""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from gripsense.errors import InputError
from gripsense.protocol import generated as g
from gripsense.slip.detector import SlipDetector

FORCE_COLUMNS = [f"f{i}_n" for i in range(8)]
# Board phases (GripState names) inside one grip; the first row in any other phase ends it.
GRIP_PHASES = ("hold", "lift", "compensating")
DEFAULTS = {name: g.CONFIG_PARAMS[name].default for name in
            ("slip_threshold_micro", "correlation_window", "ignore_after_lift", "holdoff_after_compensation_ms")}


@dataclass
class Trace:
    """A force trace: times (s), forces (N, 8 per row), optional phase per row."""

    t_s: list[float]
    forces_n: list[list[float]]
    phase: list[str] | None = None

    @property
    def period_s(self) -> float:
        if len(self.t_s) < 2:
            return 0.001
        steps = sorted(b - a for a, b in zip(self.t_s, self.t_s[1:]))
        return steps[len(steps) // 2]


@dataclass
class Analysis:
    """What the detector made of a trace."""

    determinants: list[dict] = field(default_factory=list)   # {"t_s", "determinant", "ignored"}
    slip_events: list[dict] = field(default_factory=list)    # {"t_s", "determinant"}
    reference_t_s: float | None = None
    threshold: float = 0.005
    window: int = 16
    sample_period_s: float = 0.001

    def to_dict(self) -> dict:
        return asdict(self)


def read_trace(path: str | Path) -> Trace:
    """Load a trace CSV; InputError naming the file, row and column on bad content."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except IsADirectoryError:
        raise InputError(f"trace {path} is a directory: give the trace CSV, e.g. a run folder's forces.csv") from None
    except OSError as exc:
        raise InputError(f"cannot read trace {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"trace {path}: not valid UTF-8 (byte {exc.start}); give a text CSV "
                         f"(t_s,{','.join(FORCE_COLUMNS)}[,phase]) saved as UTF-8") from None
    reader = csv.DictReader(text.splitlines())
    header = reader.fieldnames or []
    missing = [c for c in ["t_s"] + FORCE_COLUMNS if c not in header]
    if missing:
        raise InputError(f"trace {path} lacks columns {', '.join(missing)}: the header must be "
                         f"t_s,{','.join(FORCE_COLUMNS)}[,phase]")
    has_phase = "phase" in header
    t_s, forces, phase = [], [], []
    for row_no, row in enumerate(reader, start=2):
        try:
            t = float(row["t_s"])
            f = [float(row[c]) for c in FORCE_COLUMNS]
        except (TypeError, ValueError):
            raise InputError(f"trace {path} line {row_no}: t_s and f0_n..f7_n must be numbers") from None
        if not all(math.isfinite(x) for x in [t, *f]) or any(x < 0 for x in f) or any(x > 65.535 for x in f):
            raise InputError(f"trace {path} line {row_no}: forces must be finite and in 0..65.535 N")
        if t_s and t <= t_s[-1]:
            raise InputError(f"trace {path} line {row_no}: t_s must increase (got {t} after {t_s[-1]})")
        t_s.append(t)
        forces.append(f)
        if has_phase:
            phase.append((row.get("phase") or "").strip().lower())
    if not t_s:
        raise InputError(f"trace {path} has no rows")
    return Trace(t_s, forces, phase if has_phase else None)


def write_trace(path: str | Path, trace: Trace) -> None:
    """Write a trace in the format read_trace reads."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", *FORCE_COLUMNS] + (["phase"] if trace.phase is not None else []))
        for i, (t, f) in enumerate(zip(trace.t_s, trace.forces_n)):
            w.writerow([f"{t:.4f}", *(f"{x:.3f}" for x in f)] + ([trace.phase[i]] if trace.phase is not None else []))


def _grip_end(trace: Trace, start: int) -> int:
    """One past the last row of the grip that begins at `start` (all rows without phases)."""
    if trace.phase is None:
        return len(trace.t_s)
    for i in range(start, len(trace.t_s)):
        if trace.phase[i] not in GRIP_PHASES:
            return i
    return len(trace.t_s)


def analyze(trace: Trace, slip_threshold_micro: int = DEFAULTS["slip_threshold_micro"],
            correlation_window: int = DEFAULTS["correlation_window"],
            ignore_after_lift: int = DEFAULTS["ignore_after_lift"],
            holdoff_after_compensation_ms: int = DEFAULTS["holdoff_after_compensation_ms"]) -> Analysis:
    """Replay the trace through the reference detector with the firmware's ignore rules."""
    for name, value in (("slip_threshold_micro", slip_threshold_micro), ("correlation_window", correlation_window),
                        ("ignore_after_lift", ignore_after_lift),
                        ("holdoff_after_compensation_ms", holdoff_after_compensation_ms)):
        spec = g.CONFIG_PARAMS[name]
        if not spec.min <= value <= spec.max:
            raise InputError(f"{name}={value} is outside [{spec.min}, {spec.max}]")
    period = trace.period_s
    holdoff_samples = int(round(holdoff_after_compensation_ms / 1000.0 / period))
    out = Analysis(threshold=slip_threshold_micro / 1e6, window=correlation_window, sample_period_s=period)
    det = SlipDetector()
    start = 0
    if trace.phase is not None:
        holds = [i for i, p in enumerate(trace.phase) if p == "hold"]
        if not holds:
            raise InputError("trace has a phase column but no 'hold' row to take the reference X from")
        start = holds[0]
    lift_ignore = 0
    holdoff_until = -1
    for i in range(start, _grip_end(trace, start)):
        mn = [int(round(f * 1000.0)) for f in trace.forces_n[i]]
        if trace.phase is not None and trace.phase[i] == "lift":
            lift_ignore = ignore_after_lift * correlation_window   # r values, as the firmware counts them
        if not det.has_reference:
            if det.capture(mn, correlation_window):
                out.reference_t_s = trace.t_s[i]
            continue
        d = det.update(mn)
        lift_blind = lift_ignore > 0
        if lift_blind:
            lift_ignore -= 1
        if d is None:
            continue
        ignored = i < holdoff_until or lift_blind
        out.determinants.append({"t_s": trace.t_s[i], "determinant": d / 1e6, "ignored": ignored})
        if not ignored and d > slip_threshold_micro:
            out.slip_events.append({"t_s": trace.t_s[i], "determinant": d / 1e6})
            holdoff_until = i + holdoff_samples
    return out
