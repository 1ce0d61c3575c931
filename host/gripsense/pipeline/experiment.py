"""The paper's protocol in simulation: each object N times at random poses, with randomised physics.

The paper: 5 objects x 20 picks, 92 % success ("completing the entire operation without objects
slipping off or being damaged"). Trial k of object o uses the seed `seed * 1000 + k`, so a run is
reproducible and its trials can be rerun one by one with `gripsense pick --sim --object o --seed s`.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from gripsense.errors import InputError
from gripsense.objects import OBJECTS, get_object
from gripsense.pipeline.pick import PickOptions, run_pick

PAPER_SUCCESS_RATE = 0.92


@dataclass
class Trial:
    object: str
    seed: int
    success: bool
    tool: str | None
    failure_reason: str | None
    slips: int
    compensations: int
    seconds: float


@dataclass
class ExperimentResult:
    """`gripsense experiment --json` prints to_dict(): success_rate, per_object, trials, ..."""

    success_rate: float
    per_object: dict[str, dict]
    trials: list[Trial] = field(default_factory=list)
    compensation: bool = True
    firmware: str = "emulator"
    seed: int = 0
    paper_success_rate: float = PAPER_SUCCESS_RATE
    seconds: float = 0.0

    def to_dict(self) -> dict:
        d = asdict(self)
        d["trials"] = [asdict(t) for t in self.trials]
        return d


def trial_seed(seed: int, index: int) -> int:
    return seed * 1000 + index


def run_experiment(trials_per_object: int = 20, objects: list[str] | None = None, seed: int = 0,
                   compensation: bool = True, firmware: str = "emulator", cell: str | None = None,
                   out_dir: Path | None = None, progress: Callable[[str], None] | None = None) -> ExperimentResult:
    if trials_per_object < 1:
        raise InputError(f"--trials-per-object {trials_per_object}: at least 1")
    names = [get_object(o).name for o in (objects or list(OBJECTS))]
    say = progress or (lambda _t: None)
    trials: list[Trial] = []
    t0 = time.perf_counter()
    total = trials_per_object * len(names)
    for name in names:
        for k in range(trials_per_object):
            s = trial_seed(seed, k)
            r = run_pick(PickOptions(sim=True, object=name, seed=s, firmware=firmware, cell=cell,
                                     compensation=compensation, quiet=True))
            kinds = [e["kind"] for e in r.events]
            trials.append(Trial(name, s, r.success, r.tool, r.failure_reason, kinds.count("slip_detected"),
                                kinds.count("compensation_applied"), round(r.timings_s.get("total", 0.0), 3)))
            done = len(trials)
            ok = sum(t.success for t in trials)
            say(f"[{done}/{total}] {name} seed {s}: {'ok' if r.success else 'FAILED: ' + str(r.failure_reason)}"
                f"  (running success {ok}/{done})")
    per_object = {}
    for name in names:
        ts = [t for t in trials if t.object == name]
        per_object[name] = {"trials": len(ts), "successes": sum(t.success for t in ts),
                            "success_rate": sum(t.success for t in ts) / len(ts),
                            "tool": max({t.tool for t in ts}, key=lambda x: sum(t.tool == x for t in ts)),
                            "slips": sum(t.slips for t in ts), "compensations": sum(t.compensations for t in ts),
                            "failures": sorted({t.failure_reason for t in ts if not t.success})}
    result = ExperimentResult(sum(t.success for t in trials) / len(trials), per_object, trials, compensation,
                              firmware, seed, seconds=round(time.perf_counter() - t0, 1))
    if out_dir is not None:
        write_experiment(out_dir, result)
    return result


def table(result: ExperimentResult) -> str:
    """The per-object table beside the paper's overall 92 %."""
    lines = [f"{'object':14} {'tool':9} {'success':>9} {'rate':>7} {'slips':>6} {'comp.':>6}"]
    for name, r in result.per_object.items():
        lines.append(f"{name:14} {str(r['tool']):9} {r['successes']:>4}/{r['trials']:<4} {r['success_rate']:>6.0%} "
                     f"{r['slips']:>6} {r['compensations']:>6}")
    n = len(result.trials)
    ok = sum(t.success for t in result.trials)
    lines.append(f"{'overall':14} {'':9} {ok:>4}/{n:<4} {result.success_rate:>6.0%}   "
                 f"(paper: {PAPER_SUCCESS_RATE:.0%} over 100; compensation {'on' if result.compensation else 'OFF'})")
    return "\n".join(lines)


def write_experiment(out_dir: Path, result: ExperimentResult) -> Path:
    """experiment.json, trials.csv and success.png in out_dir."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the experiment folder {out_dir}: {exc.strerror}") from None
    (out_dir / "experiment.json").write_text(json.dumps(result.to_dict(), indent=2) + "\n")
    with open(out_dir / "trials.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["object", "seed", "success", "tool", "slips", "compensations", "seconds", "failure_reason"])
        for t in result.trials:
            w.writerow([t.object, t.seed, int(t.success), t.tool, t.slips, t.compensations, t.seconds,
                        t.failure_reason or ""])
    (out_dir / "table.txt").write_text(table(result) + "\n")
    _plot(out_dir / "success.png", result)
    return out_dir


def _plot(path: Path, result: ExperimentResult) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result.per_object)
    rates = [result.per_object[n]["success_rate"] * 100 for n in names]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    bars = ax.bar(names, rates, color=["tab:green" if r >= 99 else "tab:orange" for r in rates])
    for b, n in zip(bars, names):
        r = result.per_object[n]
        ax.text(b.get_x() + b.get_width() / 2, b.get_height() + 1, f"{r['successes']}/{r['trials']}",
                ha="center", fontsize=8)
    ax.axhline(PAPER_SUCCESS_RATE * 100, color="tab:red", ls="--", lw=1, label="paper overall 92 %")
    ax.axhline(result.success_rate * 100, color="k", ls=":", lw=1, label=f"this run {result.success_rate:.0%}")
    ax.set_ylim(0, 110)
    ax.set_ylabel("success (%)")
    ax.set_title(f"simulated pick and place, compensation {'on' if result.compensation else 'off'}")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
