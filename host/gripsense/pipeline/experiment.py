"""The paper's protocol in simulation: each object N times at random poses, with randomised physics.

The paper: 5 objects x 20 picks, 92 % success ("completing the entire operation without objects
slipping off or being damaged"). Trial k of object o uses the seed `seed * 1000 + k`, so a run is
reproducible and its trials can be rerun one by one with `gripsense pick --sim --object o --seed s`.

Every trial depends only on (object, trial seed, options), never on the trials before it, which is
what lets `jobs > 1` run them in worker processes and `resume` skip the ones already in
trials.csv with the same result as one uninterrupted run in one process.

`objects` may name the parametric family (MuJoCo world only): `family` draws a group per trial
from the trial seed, `family:<group>` one group (`pipeline.scenario.family_groups()`). Each
family trial's drawn object (shape, sizes, mass, friction, rest pose, tilt) is recorded in its
trials.csv row, and the per-object table has one row per group (`family:box_long`, ...).
"""

from __future__ import annotations

import csv
import io
import json
import math
import multiprocessing
import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path

from gripsense.atomic import replace_file
from gripsense.errors import GripsenseError, InputError
from gripsense.objects import OBJECTS
from gripsense.pipeline import pick as _pick
from gripsense.pipeline.pick import PickOptions, run_pick
from gripsense.pipeline.scenario import is_family
from gripsense.progress import ProgressBar
from gripsense.workers import init_worker

PAPER_SUCCESS_RATE = 0.92
DEFAULT_PROFILE = "realistic"
CONFIDENCE = 0.95

# trials.csv: the columns of before `--resume` first, then the conditions a resumed run must share.
CSV_COLUMNS = ["object", "seed", "success", "tool", "slips", "compensations", "seconds", "failure_reason",
               "failure_cause", "profile", "compensation", "firmware"]
# Added after those (a file without them still resumes: physics vertical, the rest unknown): the
# physics, the table row (the object, or family:<group>), and the trial's drawn object: rest pose,
# tilt, mass, pad friction, and for a family object its whole spec as JSON (shape, sizes, ...).
CSV_EXTRA_COLUMNS = ["physics", "group", "rest", "tilt_deg", "mass_kg", "mu", "spec"]

# Failure reason -> cause, first match wins. A reason is one message (a planning, perception or
# hardware error, matched by its opening words: "starts") or verdicts joined by "; ", matched part
# by part ("part": exactly, "part^": by its opening words). The order puts the worst outcome first
# ("no grasp; the object was crushed" counts as crushed) and the simulated world's verdicts before
# what the host saw. The "part^" rules of world.World.verdict and world.board_loop are here so that
# the table holds when the trials move to the MuJoCo world. The full reason stays in trials.csv and
# experiment.json.
FAILURE_CAUSES: list[tuple[str, str, str]] = [
    # (cause, rule, what it means)
    ("perception", "starts:no object found", "the segmenter found no target (perceive.NoObjectFound)"),
    ("perception", "starts:the target is cut by the image edge",
     "the target is cut by the image edge and the camera cannot move to see all of it"),
    ("no_decision", "starts:cannot pick:", "neither tool fits: too wide for the jaws, no flat face for the cup"),
    ("plan", "starts:pick plan:", "the motion planner refused the grasp (unreachable, unsafe, outside the pick area)"),
    ("crushed", f"part:{_pick.REASON_CRUSHED}", "squeezed past its crush force"),
    ("crushed", "part^:damaged:", "the MuJoCo world: a force on it over its damage force"),
    ("dropped", f"part:{_pick.REASON_DROPPED}", "the object slipped out of the jaws after the lift and fell"),
    ("dropped", "part^:dropped at", "the MuJoCo world: it fell from the tool"),
    ("vacuum_leak", f"part:{_pick.REASON_VACUUM_LEAK}", "the cup's seal leaked during the carry"),
    ("pushed", "part^:pushed:", "the MuJoCo world: the tool moved it before lifting it"),
    ("tipped", "part^:tipped", "the MuJoCo world: it ended tilted from its start"),
    ("not_lifted", f"part:{_pick.REASON_NOT_LIFTED}", "the jaws closed on it but it slid in the pads and stayed down"),
    ("not_lifted", "part^:never left the table", "the MuJoCo world's board loop: the pads slid up it"),
    ("not_lifted", "part^:left behind:", "the MuJoCo world: the tool touched it and rose without it"),
    # After not_lifted: the FSRs also go quiet when the object stays on the table while the jaws rise,
    # and the world's own verdict says which of the two happened.
    ("dropped", f"part:{_pick.REASON_LEFT_JAWS}", "the FSRs lost the object while carrying"),
    ("no_grasp", "part:no grasp", "the jaws closed without contact (motion.execute outcome)"),
    ("no_grasp", "part:no contact", "the MuJoCo world's board loop: the jaws closed without contact"),
    ("no_seal", "part:no seal", "the cup reached its deepest point without a seal (motion.execute outcome)"),
    ("board", "starts:the gripper board reset", "the gripper board reset during the pick (gripper.BOARD_ALARMS)"),
    ("board", "starts:the gripper board reported a fault", "the gripper board faulted during the pick (gripper.BOARD_ALARMS)"),
]
OTHER_CAUSE = "other"            # anything else (a link or firmware fault, ...): read the reason


def failure_cause(reason: str | None) -> str | None:
    """The cause key of a failure reason (FAILURE_CAUSES); None for no reason (a success)."""
    if not reason:
        return None
    parts = reason.split("; ")
    for cause, rule, _meaning in FAILURE_CAUSES:
        how, text = rule.split(":", 1)
        if ((how == "starts" and reason.startswith(text)) or (how == "part" and text in parts)
                or (how == "part^" and any(p.startswith(text) for p in parts))):
            return cause
    return OTHER_CAUSE


def wilson_ci(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a success rate (scipy.stats.binomtest); [0, 1] for no trials."""
    if trials == 0:
        return (0.0, 1.0)
    from scipy.stats import binomtest
    ci = binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def check_profile(profile: str) -> str:
    """The profile, or a one-line error; the names are the MuJoCo world's bench-error profiles."""
    from gripsense.world.bench_errors import check_profile as world_check
    return world_check(profile)


class ExperimentInterrupted(GripsenseError):
    """Ctrl-C during an experiment: what finished is in trials.csv; the message says how to go on."""

    exit_code = 130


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
    failure_cause: str | None = None       # failure_cause(failure_reason)
    group: str | None = None               # its table row: the object, or family:<group> for a family draw
    rest: str | None = None                # the scenario's rest pose (None: not recorded, an old trials.csv)
    tilt_deg: float | None = None          # these three rounded as trials.csv keeps them (a resumed trial is the same)
    mass_kg: float | None = None
    mu: float | None = None
    spec: str = ""                         # a family object's drawn ObjectSpec, JSON ("" for the catalogue)

    def key(self) -> tuple[str, int]:
        return (self.object, self.seed)

    @property
    def row(self) -> str:
        """The per-object table's row it counts in."""
        return self.group or self.object


@dataclass
class ExperimentResult:
    """`gripsense experiment --json` prints to_dict(): success_rate, ci95, per_object, failure_causes, trials, ..."""

    success_rate: float
    per_object: dict[str, dict]
    trials: list[Trial] = field(default_factory=list)
    compensation: bool = True
    firmware: str = "emulator"
    seed: int = 0
    paper_success_rate: float = PAPER_SUCCESS_RATE
    seconds: float = 0.0
    ci95: list[float] = field(default_factory=lambda: [0.0, 1.0])    # Wilson, of success_rate
    failure_causes: dict[str, dict] = field(default_factory=dict)
    profile: str = DEFAULT_PROFILE
    jobs: int = 1
    resumed: int = 0                   # trials read back from trials.csv instead of run
    physics: str = "mujoco"            # the simulated world the trials ran on (pick --physics)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["trials"] = [asdict(t) for t in self.trials]
        return d


def trial_seed(seed: int, index: int) -> int:
    return seed * 1000 + index


@dataclass(frozen=True)
class _TrialJob:
    """One trial's inputs: everything a worker process needs, and picklable."""

    object: str
    seed: int
    compensation: bool
    firmware: str
    cell: str | None
    profile: str
    physics: str = "mujoco"


def _run_trial(job: _TrialJob) -> Trial:
    r = run_pick(PickOptions(sim=True, object=job.object, seed=job.seed, firmware=job.firmware, cell=job.cell,
                             compensation=job.compensation, quiet=True, profile=job.profile,
                             physics=job.physics))
    kinds = [e["kind"] for e in r.events]
    sc = r.outcome.get("scenario") or {}
    drawn = sc.get("drawn")
    return Trial(job.object, job.seed, r.success, r.tool, r.failure_reason, kinds.count("slip_detected"),
                 kinds.count("compensation_applied"), round(r.timings_s.get("total", 0.0), 3),
                 failure_cause(r.failure_reason), group=sc.get("object", job.object) if is_family(job.object) else job.object,
                 rest=sc.get("rest"), tilt_deg=_rounded(sc.get("tilt_rad"), 3, math.degrees),
                 mass_kg=_rounded(sc.get("mass_kg"), 5), mu=_rounded(sc.get("mu"), 4),
                 spec=json.dumps(drawn, sort_keys=True) if drawn else "")


def _rounded(value, digits: int, convert=float) -> float | None:
    return None if value is None else round(convert(float(value)), digits)


def run_experiment(trials_per_object: int = 20, objects: list[str] | None = None, seed: int = 0,
                   compensation: bool = True, firmware: str = "emulator", cell: str | None = None,
                   out_dir: Path | None = None, progress: Callable[[str], None] | None = None, *,
                   profile: str = DEFAULT_PROFILE, jobs: int = 1, resume: bool = False,
                   physics: str = "mujoco") -> ExperimentResult:
    """Run the trials (in `jobs` worker processes), appending each to out_dir/trials.csv as it ends.

    `resume` reads the trials already in out_dir/trials.csv and runs only the others. Ctrl-C
    raises ExperimentInterrupted once the finished trials are on disk."""
    if trials_per_object < 1:
        raise InputError(f"--trials-per-object {trials_per_object}: at least 1")
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: at least 1")
    if resume and out_dir is None:
        raise InputError("--resume needs --out, the folder of the run to finish")
    check_profile(profile)
    from gripsense.pipeline.scenario import check_object
    from gripsense.pipeline.world_rig import check_object_physics, check_physics
    check_physics(physics)
    names = [check_object(o) for o in (objects or list(OBJECTS))]
    check_object_physics(names, physics)
    plan = [_TrialJob(name, trial_seed(seed, k), compensation, firmware, cell, profile, physics)
            for name in names for k in range(trials_per_object)]
    say = progress or (lambda _t: None)
    conditions = {"profile": profile, "compensation": str(int(compensation)), "firmware": firmware, "physics": physics}
    finished: dict[tuple[str, int], Trial] = {}
    if resume:
        finished = _read_trials(out_dir / "trials.csv", {(j.object, j.seed) for j in plan}, conditions)
    resumed = len(finished)
    pending = [j for j in plan if (j.object, j.seed) not in finished]
    plural = "s" if len(names) > 1 else ""
    say(f"experiment: {len(plan)} trials ({len(names)} object{plural} x {trials_per_object}), profile {profile}, "
        f"compensation {'on' if compensation else 'OFF'}, physics {physics}, firmware {firmware}, "
        f"{jobs} job{'s' if jobs > 1 else ''}"
        + (f"; {resumed} already in {out_dir / 'trials.csv'}" if resume else ""))
    log = _TrialLog(out_dir, conditions, [finished[(j.object, j.seed)] for j in plan if (j.object, j.seed) in finished])
    t0 = time.perf_counter()
    ticker = _Ticker(len(plan), sum(t.success for t in finished.values()), resumed, say)

    def record(trial: Trial) -> None:
        finished[trial.key()] = trial
        log.append(trial)
        ticker.tick(trial)

    try:
        if jobs == 1 or len(pending) <= 1:
            for job in pending:
                record(_run_trial(job))
        else:
            _run_parallel(pending, min(jobs, len(pending)), record)
    except KeyboardInterrupt:
        where = out_dir / "trials.csv" if out_dir is not None else None
        keep = (f"kept in {where}; `gripsense experiment --resume --out {out_dir}` with the same options runs the rest"
                if where else "not kept (no --out)")
        raise ExperimentInterrupted(f"interrupted after {len(finished)} of {len(plan)} trials: the finished ones are "
                                    f"{keep}") from None
    finally:
        log.close()
    trials = [finished[(j.object, j.seed)] for j in plan]      # plan order, whatever order they ended in
    result = _summarise(trials, _rows(trials, names), compensation, firmware, seed, profile, jobs, resumed,
                        round(time.perf_counter() - t0, 1))
    result.physics = physics
    if out_dir is not None:
        write_experiment(out_dir, result)
    return result


def _rows(trials: list[Trial], names: list[str]) -> list[str]:
    """The per-object table's rows in order: each catalogue object, and for a family name the
    groups its trials drew (in `family_groups()` order)."""
    from gripsense.pipeline.scenario import family_groups
    order = {f"family:{g}": k for k, g in enumerate(family_groups())}
    rows: list[str] = []
    for name in names:
        if is_family(name):
            drawn = {t.row for t in trials if t.object == name}
            rows += [r for r in sorted(drawn, key=lambda r: (order.get(r, len(order)), r)) if r not in rows]
        elif name not in rows:
            rows.append(name)
    return rows


def _run_parallel(pending: list[_TrialJob], workers: int, record: Callable[[Trial], None]) -> None:
    """Run the jobs in `workers` processes, recording each trial as it ends.

    'spawn', not fork: a forked worker would inherit the parent's simulator, torch and simavr state
    (threads, open libraries); a spawned one starts clean and draws everything from its trial seed."""
    context = multiprocessing.get_context("spawn")
    # The workers are started with SIGINT ignored (they inherit it across exec, and the initializer
    # repeats it), so that Ctrl-C reaches only this process.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=init_worker,
                                   initargs=(os.getpid(),))
        futures = {pool.submit(_run_trial, job) for job in pending}
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        while futures:
            done, futures = wait(futures, return_when=FIRST_COMPLETED)
            for f in done:
                record(f.result())
    except BaseException:
        for f in futures:
            f.cancel()
        # The running trials are abandoned: stop their processes now rather than wait for them.
        for p in list(getattr(pool, "_processes", {}).values()):
            p.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


class _Ticker:
    """The progress line after each trial: the bar with ETA (gripsense.progress), and the running success."""

    def __init__(self, total: int, ok: int, done: int, say: Callable[[str], None]):
        self.ok = ok
        self.bar = ProgressBar(total, say, done=done)

    def tick(self, trial: Trial) -> None:
        self.ok += trial.success
        done = self.bar.done + 1
        verdict = "ok" if trial.success else f"FAILED ({trial.failure_cause}): {trial.failure_reason}"
        self.bar.step(f"success {self.ok}/{done} ({self.ok / done:.0%})  {trial.object} seed {trial.seed}: {verdict}")


class _TrialLog:
    """trials.csv written as the trials end, one flushed row each, so that a killed run keeps them.

    Rows are in the order the trials ended; write_experiment rewrites the file in plan order."""

    def __init__(self, out_dir: Path | None, conditions: dict, kept: list[Trial]):
        self.conditions, self.fh, self.writer = conditions, None, None
        if out_dir is None:
            return
        _make_dir(out_dir)
        # The header and the trials a --resume kept replace the file whole before any row is
        # appended: truncating it in place would lose those trials to a kill in between.
        replace_file(out_dir / "trials.csv", _csv_text([_csv_row(t, conditions) for t in kept]))
        self.fh = open(out_dir / "trials.csv", "a", newline="")
        self.writer = csv.writer(self.fh)

    def append(self, t: Trial) -> None:
        if self.writer is None:
            return
        self.writer.writerow(_csv_row(t, self.conditions))
        self.fh.flush()

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()
            self.fh = self.writer = None


def _csv_row(t: Trial, conditions: dict) -> list:
    opt = lambda v: "" if v is None else v
    return [t.object, t.seed, int(t.success), t.tool, t.slips, t.compensations, t.seconds, t.failure_reason or "",
            t.failure_cause or "", conditions["profile"], conditions["compensation"], conditions["firmware"],
            conditions["physics"], t.row, t.rest or "", opt(t.tilt_deg), opt(t.mass_kg), opt(t.mu), t.spec]


def _csv_text(rows: list[list]) -> str:
    """trials.csv's text: the header, then `rows`."""
    out = io.StringIO(newline="")
    w = csv.writer(out)
    w.writerow(CSV_COLUMNS + CSV_EXTRA_COLUMNS)
    w.writerows(rows)
    return out.getvalue()


def _read_trials(path: Path, planned: set[tuple[str, int]], conditions: dict) -> dict[tuple[str, int], Trial]:
    """The finished trials in trials.csv, refusing any that another set of options made."""
    if not path.exists():
        return {}
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"--resume: cannot read {path}: {exc}") from None
    out: dict[tuple[str, int], Trial] = {}
    for n, row in enumerate(rows, start=2):
        missing = [c for c in CSV_COLUMNS if row.get(c) is None]
        if missing:
            raise InputError(f"--resume: {path} line {n} has no {', '.join(missing)} (written before --resume, or "
                             "cut short): rerun without --resume")
        for key, want in conditions.items():
            have = row.get(key)
            if key == "physics" and have is None:
                have = "vertical"          # written before the physics column: only vertical runs resumed
            if have != want:
                raise InputError(f"--resume: {path} line {n} was run with {key} {have}, this run asks {want}: "
                                 "use the same options or another --out")
        num = lambda key: float(row[key]) if row.get(key) else None
        try:
            t = Trial(row["object"], int(row["seed"]), row["success"] == "1", row["tool"] or None,
                      row["failure_reason"] or None, int(row["slips"]), int(row["compensations"]),
                      float(row["seconds"]), row["failure_cause"] or None, group=row.get("group") or row["object"],
                      rest=row.get("rest") or None, tilt_deg=num("tilt_deg"),
                      mass_kg=num("mass_kg"), mu=num("mu"), spec=row.get("spec") or "")
        except ValueError as exc:
            raise InputError(f"--resume: {path} line {n}: {exc}") from None
        if t.key() not in planned:
            raise InputError(f"--resume: {path} line {n} is {t.object} seed {t.seed}, which this run would not make: "
                             "use the same --seed and --objects, or another --out")
        out[t.key()] = t
    return out


def _summarise(trials: list[Trial], names: list[str], compensation: bool, firmware: str, seed: int, profile: str,
               jobs: int, resumed: int, seconds: float) -> ExperimentResult:
    per_object = {}
    for name in names:
        ts = [t for t in trials if t.row == name]
        ok = sum(t.success for t in ts)
        per_object[name] = {"trials": len(ts), "successes": ok,
                            "success_rate": ok / len(ts),
                            "ci95": [round(v, 4) for v in wilson_ci(ok, len(ts))],
                            "tool": max({t.tool for t in ts}, key=lambda x: sum(t.tool == x for t in ts)),
                            "slips": sum(t.slips for t in ts), "compensations": sum(t.compensations for t in ts),
                            "failures": sorted({t.failure_reason for t in ts if not t.success}),
                            "failure_causes": _count(t.failure_cause for t in ts if not t.success)}
    ok = sum(t.success for t in trials)
    return ExperimentResult(ok / len(trials), per_object, trials, compensation, firmware, seed, seconds=seconds,
                            ci95=[round(v, 4) for v in wilson_ci(ok, len(trials))],
                            failure_causes=_failure_causes(trials), profile=profile, jobs=jobs, resumed=resumed)


def _count(items) -> dict[str, int]:
    counts: dict[str, int] = {}
    for x in items:
        counts[x] = counts.get(x, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def _failure_causes(trials: list[Trial]) -> dict[str, dict]:
    """The failed trials grouped by cause, most frequent first: count, share of all trials, and the
    objects and full reasons with their counts."""
    failed = [t for t in trials if not t.success]
    meanings: dict[str, list[str]] = {}
    for cause, _rule, meaning in FAILURE_CAUSES:
        meanings.setdefault(cause, []).append(meaning)
    out = {}
    for cause, n in _count(t.failure_cause or OTHER_CAUSE for t in failed).items():
        ts = [t for t in failed if (t.failure_cause or OTHER_CAUSE) == cause]
        out[cause] = {"count": n, "share_of_trials": round(n / len(trials), 4),
                      "meaning": "; ".join(meanings.get(cause, ["not in the table: read the reasons"])),
                      "objects": _count(t.row for t in ts),
                      "reasons": _count(t.failure_reason or "" for t in ts)}
    return out


def _make_dir(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the experiment folder {out_dir}: {exc.strerror}") from None


def _ci(ci) -> str:
    return f"{ci[0]:.0%}-{ci[1]:.0%}"


def table(result: ExperimentResult) -> str:
    """The per-object table beside the paper's overall 92 %, each rate with its 95 % Wilson interval,
    then the failure-cause table."""
    lines = [f"{'object':18} {'tool':9} {'success':>9} {'rate':>7} {'95% CI':>10} {'slips':>6} {'comp.':>6}"]
    for name, r in result.per_object.items():
        lines.append(f"{name:18} {str(r['tool']):9} {r['successes']:>4}/{r['trials']:<4} {r['success_rate']:>6.0%} "
                     f"{_ci(r['ci95']):>10} {r['slips']:>6} {r['compensations']:>6}")
    n = len(result.trials)
    ok = sum(t.success for t in result.trials)
    lines.append(f"{'overall':18} {'':9} {ok:>4}/{n:<4} {result.success_rate:>6.0%} {_ci(result.ci95):>10}   "
                 f"(paper: {PAPER_SUCCESS_RATE:.0%} over 100; compensation {'on' if result.compensation else 'OFF'}; "
                 f"profile {result.profile})")
    return "\n".join(lines) + "\n\n" + cause_table(result)


def cause_table(result: ExperimentResult) -> str:
    """The failed trials by cause: count, share of all trials, which objects, one reason as an example."""
    if not result.failure_causes:
        return "failure causes: none, every trial succeeded"
    n = len(result.trials)
    lines = [f"{'failure cause':14} {'count':>5} {'share':>6}  {'objects':28} example reason"]
    for cause, c in result.failure_causes.items():
        objects = ", ".join(f"{o} {k}" for o, k in c["objects"].items())
        example = next(iter(c["reasons"]), "")           # the most frequent
        lines.append(f"{cause:14} {c['count']:>5} {c['count'] / n:>6.0%}  {objects:28} {example[:90]}")
    return "\n".join(lines)


def write_experiment(out_dir: Path, result: ExperimentResult) -> Path:
    """experiment.json, trials.csv (in trial order), table.txt and success.png in out_dir."""
    _make_dir(out_dir)
    replace_file(out_dir / "experiment.json", json.dumps(result.to_dict(), indent=2) + "\n")
    conditions = {"profile": result.profile, "compensation": str(int(result.compensation)),
                  "firmware": result.firmware, "physics": result.physics}
    replace_file(out_dir / "trials.csv", _csv_text([_csv_row(t, conditions) for t in result.trials]))
    replace_file(out_dir / "table.txt", table(result) + "\n")
    _plot(out_dir / "success.png", result)
    return out_dir


def _plot(path: Path, result: ExperimentResult) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result.per_object)
    rates = [result.per_object[n]["success_rate"] * 100 for n in names]
    fig, ax = plt.subplots(figsize=(max(7.0, 0.55 * len(names)), 3.6 if len(names) <= 6 else 4.4))
    # The Wilson interval as the error bar: with 20 trials an object at 100 % is only known to be >= 84 %.
    err = [[rates[i] - result.per_object[n]["ci95"][0] * 100 for i, n in enumerate(names)],
           [result.per_object[n]["ci95"][1] * 100 - rates[i] for i, n in enumerate(names)]]
    bars = ax.bar(names, rates, yerr=err, capsize=3, ecolor="0.3",
                  color=["tab:green" if r >= 99 else "tab:orange" for r in rates])
    for b, n in zip(bars, names):
        r = result.per_object[n]
        ax.text(b.get_x() + b.get_width() / 2, r["ci95"][1] * 100 + 1, f"{r['successes']}/{r['trials']}",
                ha="center", fontsize=8)
    ax.axhline(PAPER_SUCCESS_RATE * 100, color="tab:red", ls="--", lw=1, label="paper overall 92 %")
    ax.axhline(result.success_rate * 100, color="k", ls=":", lw=1,
               label=f"this run {result.success_rate:.0%} (95 % CI {_ci(result.ci95)})")
    if len(names) > 6:                       # family groups: long names
        ax.tick_params(axis="x", labelrotation=45, labelsize=7)
    ax.set_ylim(0, 112)
    ax.set_ylabel("success (%)")
    ax.set_title(f"simulated pick and place, compensation {'on' if result.compensation else 'off'}, "
                 f"profile {result.profile}; bars: 95 % Wilson interval")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
