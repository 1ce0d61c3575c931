"""`gripsense experiment` with a small trial count: the table, the JSON keys, the report folder,
Wilson intervals, failure causes, --jobs, --resume, Ctrl-C and --profile."""

import csv
import json
import math
from dataclasses import asdict

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripsense.cli import main
from gripsense.pipeline import experiment
from gripsense.pipeline.experiment import Trial, failure_cause, run_experiment, trial_seed, wilson_ci

# Two fast objects, one per tool; the ball slips and compensates (seed 0), so the board's events
# are part of what --jobs and --resume must reproduce.
OBJECTS = ["wooden_block", "ball"]
TRIALS = 2


def _same(trials):
    """A trial without its wall time, the only field that may differ between runs."""
    return [{k: v for k, v in asdict(t).items() if k != "seconds"} for t in trials]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    out = tmp_path_factory.mktemp("jobs1")
    return out, run_experiment(TRIALS, OBJECTS, seed=0, out_dir=out, jobs=1)


def test_small_experiment_reports_rates_per_object(tmp_path, capsys):
    out_dir = tmp_path / "exp"
    assert main(["experiment", "--trials-per-object", "1", "--objects", "ball", "box", "--seed", "3",
                 "--json", "--out", str(out_dir)]) == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r["per_object"]) == {"ball", "box"}
    assert r["success_rate"] == sum(t["success"] for t in r["trials"]) / 2
    assert [t["seed"] for t in r["trials"]] == [trial_seed(3, 0)] * 2
    assert r["per_object"]["box"]["tool"] == "vacuum" and r["paper_success_rate"] == 0.92
    assert {p.name for p in out_dir.iterdir()} == {"experiment.json", "trials.csv", "table.txt", "success.png"}
    ok = sum(t["success"] for t in r["trials"])
    assert r["ci95"] == pytest.approx(list(wilson_ci(ok, 2)), abs=1e-4)
    for o in r["per_object"].values():
        assert o["ci95"] == pytest.approx(list(wilson_ci(o["successes"], 1)), abs=1e-4)
    assert r["profile"] == "realistic"
    assert sum(c["count"] for c in r["failure_causes"].values()) == 2 - ok
    saved = json.loads((out_dir / "experiment.json").read_text())
    assert saved["ci95"] == r["ci95"] and saved["failure_causes"] == r["failure_causes"]
    text = (out_dir / "table.txt").read_text()
    assert "95% CI" in text and "failure cause" in text


def test_experiment_refuses_zero_trials(capsys):
    assert main(["experiment", "--trials-per-object", "0", "--out", "/tmp/never"]) == 2
    assert "at least 1" in capsys.readouterr().err


@pytest.mark.parametrize("k, n, low, high", [
    (20, 20, 0.8389, 1.0),          # the paper's per-object count, all placed
    (92, 100, 0.8500, 0.9589),      # the paper's overall 92 %
    (0, 10, 0.0, 0.2775),
    (19, 20, 0.7639, 0.9911),
])
def test_wilson_interval_known_values(k, n, low, high):
    lo, hi = wilson_ci(k, n)
    assert lo == pytest.approx(low, abs=5e-4) and hi == pytest.approx(high, abs=5e-4)
    # and the textbook formula, z = 1.959964
    z, p = 1.959964, k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert (lo, hi) == pytest.approx((centre - half, centre + half), abs=1e-6)


def test_failure_causes_of_the_reasons_the_pick_gives():
    from gripsense.config.cell import load_cell
    from gripsense.arm.pose import Pose
    from gripsense.motion.planner import PlanError, plan_pick
    from gripsense.pipeline.perceive import NoObjectFound, perceive
    from gripsense.pipeline.pick import _failure
    from gripsense.pipeline.result import PickResult

    def verdict(outcome, tool, truth, carried=()):
        return "; ".join(_failure(outcome, PickResult(success=False, object="x"), tool, truth, list(carried)))

    assert failure_cause(verdict("placed", "parallel", {"dropped": True, "lifted": True})) == "dropped"
    assert failure_cause(verdict("placed", "parallel", {"crushed": True, "dropped": True})) == "crushed"
    assert failure_cause(verdict("placed", "parallel", {"lifted": False})) == "not_lifted"
    assert failure_cause(verdict("no grasp", "parallel", {"lifted": False})) == "no_grasp"
    assert failure_cause(verdict("no seal", "vacuum", {})) == "no_seal"
    assert failure_cause(verdict("placed", "vacuum", {}, [{"kind": "vacuum_leak"}])) == "vacuum_leak"
    # the ablation's bottle: it stays on the table and the FSRs go quiet as the jaws rise
    from gripsense.pipeline.pick import REASON_LEFT_JAWS, REASON_NOT_LIFTED
    assert failure_cause(f"{REASON_NOT_LIFTED}; {REASON_LEFT_JAWS}") == "not_lifted"
    assert failure_cause(REASON_LEFT_JAWS) == "dropped"
    with pytest.raises(NoObjectFound) as nothing:
        perceive(None, np.eye(4), {}, mask=np.zeros((8, 8), bool))
    assert failure_cause(str(nothing.value)) == "perception"
    with pytest.raises(PlanError) as outside:
        plan_pick(Pose(np.array([0.9, 0.0, 0.05]), Rotation.from_euler("x", 180, degrees=True)), "parallel",
                  load_cell())
    assert "; " in str(outside.value) and failure_cause(str(outside.value)) == "plan"
    # the MuJoCo world's verdicts (world.World.verdict, world.board_loop), for when the trials run there
    assert failure_cause("pushed: its centre moved 12 mm before it was lifted; tipped 31 deg") == "pushed"
    assert failure_cause("damaged: 9.1 N on it, over its 4.0 N damage force; dropped at t = 2.100 s") == "crushed"
    assert failure_cause("never left the table: the pads slid up it") == "not_lifted"
    assert failure_cause("link: no reply from the board in 0.2 s") == "other"
    assert failure_cause(None) is None and failure_cause("") is None


def test_jobs_2_gives_the_trials_of_jobs_1(baseline, tmp_path):
    _, one = baseline
    assert sum(t.slips for t in one.trials) > 0        # the board's slip events are part of what must match
    two = run_experiment(TRIALS, OBJECTS, seed=0, out_dir=tmp_path, jobs=2)
    assert [t.key() for t in two.trials] == [(o, trial_seed(0, k)) for o in OBJECTS for k in range(TRIALS)]
    assert _same(two.trials) == _same(one.trials)
    assert two.per_object == one.per_object and two.ci95 == one.ci95 and two.jobs == 2
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert [(r["object"], int(r["seed"])) for r in rows] == [t.key() for t in one.trials]   # rewritten in order


def test_resume_runs_only_the_missing_trials(baseline, tmp_path, monkeypatch):
    out_one, one = baseline
    lines = (out_one / "trials.csv").read_text().splitlines(keepends=True)
    (tmp_path / "trials.csv").write_text(lines[0] + lines[2])      # a run killed after its second trial
    ran = []
    real = experiment._run_trial
    monkeypatch.setattr(experiment, "_run_trial", lambda job: ran.append((job.object, job.seed)) or real(job))
    again = run_experiment(TRIALS, OBJECTS, seed=0, out_dir=tmp_path, jobs=1, resume=True)
    kept = lines[2].split(",")[:2]
    assert (kept[0], int(kept[1])) not in ran and len(ran) == len(one.trials) - 1
    assert _same(again.trials) == _same(one.trials) and again.per_object == one.per_object
    assert again.resumed == 1


def _fake_trial(job):
    return Trial(job.object, job.seed, job.seed % 2 == 0, "vacuum", None if job.seed % 2 == 0 else "no seal",
                 0, 0, 0.1, None if job.seed % 2 == 0 else "no_seal")


def test_resume_refuses_trials_of_other_options(tmp_path, monkeypatch):
    monkeypatch.setattr(experiment, "_run_trial", _fake_trial)
    run_experiment(2, ["box"], seed=0, out_dir=tmp_path)
    with pytest.raises(experiment.InputError, match="compensation 1, this run asks 0"):
        run_experiment(2, ["box"], seed=0, compensation=False, out_dir=tmp_path, resume=True)
    with pytest.raises(experiment.InputError, match="box seed 0, which this run would not make"):
        run_experiment(2, ["box"], seed=4, out_dir=tmp_path, resume=True)
    assert main(["experiment", "--resume"]) == 2


def test_ctrl_c_keeps_the_finished_trials(tmp_path, monkeypatch, capsys):
    calls = []

    def interrupted_on_the_third(job):
        calls.append(job)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return _fake_trial(job)

    monkeypatch.setattr(experiment, "_run_trial", interrupted_on_the_third)
    out = tmp_path / "run"
    assert main(["experiment", "--trials-per-object", "4", "--objects", "box", "--out", str(out)]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("gripsense: interrupted after 2 of 4 trials") and "--resume" in err[-1]
    assert "Traceback" not in "\n".join(err)
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert [int(r["seed"]) for r in rows] == [0, 1] and rows[1]["failure_cause"] == "no_seal"
    monkeypatch.setattr(experiment, "_run_trial", _fake_trial)
    r = run_experiment(4, ["box"], out_dir=out, resume=True)
    assert r.resumed == 2 and [t.seed for t in r.trials] == [0, 1, 2, 3]
    assert r.failure_causes["no_seal"]["count"] == 2
    assert r.per_object["box"]["ci95"] == [round(v, 4) for v in wilson_ci(2, 4)]


def test_profile_reaches_each_trial_and_the_report(tmp_path, monkeypatch):
    seen = []

    class Picked:
        success, tool, failure_reason, events, timings_s, outcome = True, "vacuum", None, [], {"total": 0.1}, {}

    monkeypatch.setattr(experiment, "run_pick", lambda opts: seen.append(opts.profile) or Picked())
    r = run_experiment(2, ["box"], out_dir=tmp_path, profile="harsh")
    assert seen == ["harsh", "harsh"] and r.profile == "harsh"
    assert json.loads((tmp_path / "experiment.json").read_text())["profile"] == "harsh"
    from gripsense.pipeline.scenario import draw_scenario
    assert draw_scenario("box", 3, profile="ideal").to_dict()["profile"] == "ideal"


def test_bad_profile_is_a_one_line_error(tmp_path, capsys):
    assert main(["experiment", "--profile", "nice", "--out", str(tmp_path / "never")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "gripsense: error: --profile nice: choose ideal, realistic or harsh"
    assert not (tmp_path / "never").exists()
    assert main(["experiment", "--jobs", "0", "--out", str(tmp_path / "never")]) == 2
    assert "--jobs 0: at least 1" in capsys.readouterr().err
