"""`gripsense bench clear`: clear many seeded scenes under each condition; success per attempt, objects cleared, picks per hour (simulated arm time) with 95 % CIs, and the ablations table.

Conditions (`CONDITIONS`): full (both tools, compensation on), no_compensation, jaw_only,
cup_only; every condition clears the same scenes (scene seed = `scene_seed(seed, i)`, its size
drawn in the objects range from the same seed). Each finished scene is appended to
`scenes.csv` in the output folder as it ends (flushed and synced; its attempts to
`attempts.csv`: condition, scene, attempt, object, tool, success, failure_reason), so Ctrl-C or a kill keeps
what finished and `--resume` runs only the rest; `summary.json` and `table.txt` are rewritten
(atomically) at the end.

Intervals: per-attempt success and objects cleared are Wilson intervals over all attempts /
objects (`pipeline.experiment.wilson_ci`); picks per hour is the mean over scenes with a
Student-t 95 % interval (scipy.stats) — the scenes, not the attempts, are the independent units.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripsense.atomic import replace_file
from gripsense.clearing.loop import ClearOptions, run_clear
from gripsense.clearing.scene import check_count, generate_scene
from gripsense.clearing.timing import STAGES, format_stages
from gripsense.config.cell import load_cell
from gripsense.errors import InputError
from gripsense.workers import init_worker

CONDITIONS = {
    "full": {"mode": "both", "compensation": True},
    "no_compensation": {"mode": "both", "compensation": False},
    "jaw_only": {"mode": "jaw", "compensation": True},
    "cup_only": {"mode": "cup", "compensation": True},
}
FIELDS = ["condition", "scene", "scene_seed", "objects", "cleared", "attempts", "successes", "arm_time_s",
          "picks_per_hour", "crushed", "dropped_outside", "stopped_because"]


def scene_seed(seed: int, i: int) -> int:
    return int(np.random.default_rng([seed, 16, 2, i]).integers(2 ** 31))


def scene_size(seed: int, i: int, lo: int, hi: int) -> int:
    return int(np.random.default_rng([seed, 16, 3, i]).integers(lo, hi + 1))


def _read_done(path: Path) -> dict[tuple[str, int], dict]:
    if not path.exists():
        return {}
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if rows and set(FIELDS) - set(rows[0]):
        raise InputError(f"{path} is not a `bench clear` scenes table: start a new --out folder")
    return {(r["condition"], int(r["scene"])): r for r in rows}


@dataclass(frozen=True)
class _Params:
    """What every scene of a run shares (picklable: a worker process gets it with each task)."""

    seed: int
    lo: int
    hi: int
    firmware: str
    profile: str
    max_attempts: int | None
    cell: str | None


_SCENES: dict = {}          # per process: the scene last generated (a scene's conditions run one after another)


def _scene(i: int, p: _Params):
    key = (i, p)
    if key not in _SCENES:
        _SCENES.clear()
        _SCENES[key] = generate_scene(scene_size(p.seed, i, p.lo, p.hi), scene_seed(p.seed, i),
                                      cell=load_cell(p.cell), profile=p.profile)
    return _SCENES[key]


def _run_task(task: tuple[int, str, _Params]) -> tuple[dict, list[dict]]:
    """Clear scene i under one condition: its scenes.csv row and its attempts.csv rows (in a worker or here)."""
    i, cond, p = task
    ss = scene_seed(p.seed, i)
    r = run_clear(_scene(i, p), ClearOptions(seed=ss, max_attempts=p.max_attempts, firmware=p.firmware, cell=p.cell,
                                             profile=p.profile, quiet=True, **CONDITIONS[cond]))
    row = {"condition": cond, "scene": i, "scene_seed": ss, "objects": r.objects, "cleared": r.cleared,
           "attempts": r.attempts, "successes": r.successes, "arm_time_s": round(r.arm_time_s, 3),
           "picks_per_hour": round(r.picks_per_hour, 2), "crushed": r.crushed,
           "dropped_outside": r.dropped_outside, "stopped_because": r.stopped_because}
    attempts = [{"condition": cond, "scene": i, "attempt": a.index + 1, "object": a.object, "tool": a.tool,
                 "success": int(a.success), "failure_reason": a.failure_reason or "",
                 "stages_s": _stages_text(a.stages_s)} for a in r.attempt_list]
    return row, attempts


def _results(tasks: list, jobs: int):
    """(row, attempts) of each task as it ends: here one after another, or in `jobs` worker processes."""
    if jobs <= 1 or len(tasks) <= 1:
        yield from map(_run_task, tasks)
        return
    import multiprocessing
    # spawn: a fresh interpreter per worker (nothing of MuJoCo or the board emulator forked from here)
    pool = multiprocessing.get_context("spawn").Pool(min(jobs, len(tasks)), initializer=init_worker,
                                                     initargs=(os.getpid(),))
    try:
        yield from pool.imap_unordered(_run_task, tasks)
        pool.close()
    finally:
        pool.terminate()            # Ctrl-C or an error: the scenes still running are dropped (--resume reruns them)
        pool.join()


def run_bench(scenes: int, objects: tuple[int, int], seed: int, conditions: list[str], out: Path,
              resume: bool = False, firmware: str = "emulator", profile: str = "realistic",
              max_attempts: int | None = None, cell: str | None = None, say=print, jobs: int = 1) -> dict:
    lo, hi = (check_count(n) for n in objects)
    if lo > hi or scenes < 1:
        raise InputError(f"--scenes {scenes} --objects {lo} {hi}: give at least one scene and low <= high")
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: give 1 or more worker processes")
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown:
        raise InputError(f"unknown condition {unknown[0]!r}: choose from {', '.join(CONDITIONS)}")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scenes.csv"
    if path.exists() and not resume:
        raise InputError(f"{path} exists: add --resume to go on with it, or give another --out folder")
    done = _read_done(path)
    _drop_unfinished_attempts(out / "attempts.csv", done)
    params = _Params(seed, lo, hi, firmware, profile, max_attempts, cell)
    tasks = [(i, cond, params) for i in range(scenes) for cond in conditions if (cond, i) not in done]
    _append(path, FIELDS, [])
    for row, attempts in _results(tasks, jobs):
        # its attempts first, then the scene's row: a scene without its row is rerun whole by --resume
        _append(out / "attempts.csv", ATTEMPT_FIELDS, attempts)
        _append(path, FIELDS, [row])
        done[(row["condition"], row["scene"])] = {k: str(v) for k, v in row.items()}
        say(f"scene {row['scene'] + 1}/{scenes} {row['condition']}: {row['cleared']}/{row['objects']} cleared, "
            f"{row['successes']}/{row['attempts']} attempts, {row['picks_per_hour']:.0f} picks/h")
    rows = [r for (c, i), r in done.items() if c in conditions and i < scenes]
    summary = summarise(rows, conditions, _read_attempts(out / "attempts.csv", scenes))
    replace_file(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    replace_file(out / "table.txt", table(summary) + "\n")
    return summary


ATTEMPT_FIELDS = ["condition", "scene", "attempt", "object", "tool", "success", "failure_reason", "stages_s"]


def _append(path: Path, fields: list[str], rows: list[dict]) -> None:
    """Append rows to a CSV table, synced (its header first if new; an older table keeps its own columns)."""
    new = not path.exists()
    if not new:
        with open(path, newline="") as fh:
            fields = next(csv.reader(fh), fields)
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fields, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerows(rows)
        fh.flush()
        os.fsync(fh.fileno())


def _drop_unfinished_attempts(path: Path, done: dict) -> None:
    """--resume after a kill: drop the attempts rows of scenes that have no scenes.csv row yet.

    A scene's attempts are appended before its row (`run_bench`), so a kill between the two leaves
    them without it; the scene is rerun whole and its attempts appended again, which counted them
    twice in the per-stage means. The table is replaced atomically: a kill here keeps the old one."""
    if not path.exists():
        return
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        fields, rows = reader.fieldnames or ATTEMPT_FIELDS, list(reader)
    keep = [r for r in rows if (r["condition"], int(r["scene"])) in done]
    if len(keep) == len(rows):
        return
    buf = io.StringIO()
    w = csv.DictWriter(buf, fields, extrasaction="ignore")
    w.writeheader()
    w.writerows(keep)
    replace_file(path, buf.getvalue())


def _stages_text(stages: dict[str, float]) -> str:
    """attempts.csv's stages_s cell: `stage=seconds` pairs, space-separated."""
    return " ".join(f"{k}={v:.3f}" for k, v in stages.items())


def _read_attempts(path: Path, scenes: int) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return [r for r in csv.DictReader(fh) if int(r["scene"]) < scenes]


def mean_stages(attempts: list[dict]) -> dict[str, float]:
    """Mean arm seconds per attempt in each stage, over attempts.csv rows (an older table without stages_s: {})."""
    sums: dict[str, float] = {}
    timed = [a for a in attempts if a.get("stages_s")]
    for a in timed:
        for pair in a["stages_s"].split():
            k, v = pair.split("=")
            sums[k] = sums.get(k, 0.0) + float(v)
    return {k: round(sums[k] / len(timed), 3) for k in STAGES if k in sums}


def _t_ci(values: list[float]) -> tuple[float, float, float]:
    from scipy import stats
    if not values:
        return (0.0, 0.0, 0.0)
    m = float(np.mean(values))
    if len(values) < 2:
        return (m, float("nan"), float("nan"))
    half = float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / math.sqrt(len(values)))
    return (m, max(0.0, m - half), m + half)          # a rate is never below 0


def summarise(rows: list[dict], conditions: list[str], attempts: list[dict] = ()) -> dict:
    from gripsense.pipeline.experiment import wilson_ci
    out = {}
    for cond in conditions:
        rs = [r for r in rows if r["condition"] == cond]
        n = lambda key: sum(int(r[key]) for r in rs)
        objs, cleared, att, succ = n("objects"), n("cleared"), n("attempts"), n("successes")
        pph = _t_ci([float(r["picks_per_hour"]) for r in rs])
        out[cond] = {"scenes": len(rs), "objects": objs, "cleared": cleared,
                     "cleared_rate": cleared / objs if objs else 0.0, "cleared_ci": wilson_ci(cleared, objs),
                     "attempts": att, "successes": succ, "success_rate": succ / att if att else 0.0,
                     "success_ci": wilson_ci(succ, att), "picks_per_hour": pph[0], "picks_per_hour_ci": pph[1:],
                     "crushed": n("crushed"), "dropped_outside": n("dropped_outside"),
                     "stages_s": mean_stages([a for a in attempts if a["condition"] == cond])}
    return out


def table(summary: dict) -> str:
    """One line per condition: cleared and success per attempt (Wilson 95 %), picks/hour (t 95 %), crushed, dropped."""
    cols = ("condition", "scenes", "objects cleared", "success per attempt", "picks/hour [95% CI]", "crushed",
            "dropped outside")
    rows = []
    for cond, s in summary.items():
        (c0, c1), (a0, a1), (p0, p1) = s["cleared_ci"], s["success_ci"], s["picks_per_hour_ci"]
        rows.append((cond, str(s["scenes"]),
                     f"{s['cleared']}/{s['objects']} {s['cleared_rate']:.0%} [{c0:.0%}-{c1:.0%}]",
                     f"{s['successes']}/{s['attempts']} {s['success_rate']:.0%} [{a0:.0%}-{a1:.0%}]",
                     f"{s['picks_per_hour']:.0f} [{p0:.0f}-{p1:.0f}]", str(s["crushed"]), str(s["dropped_outside"])))
    widths = [max(len(r[i]) for r in rows + [cols]) for i in range(len(cols))]
    lines = ["  ".join(v.ljust(w) if i == 0 else v.rjust(w) for i, (v, w) in enumerate(zip(r, widths)))
             for r in [cols] + rows]
    # where an attempt's arm time goes, per condition (what stands between the cell and its picks per hour)
    lines += [f"{cond}: arm time per attempt: {format_stages(s['stages_s'])}" for cond, s in summary.items()
              if s.get("stages_s")]
    return "\n".join(lines)
