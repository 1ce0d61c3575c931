"""`gripsense experiment` with a small trial count: the table, the JSON keys, the report folder."""

import json

from gripsense.cli import main
from gripsense.pipeline.experiment import trial_seed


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


def test_experiment_refuses_zero_trials(capsys):
    assert main(["experiment", "--trials-per-object", "0", "--out", "/tmp/never"]) == 2
    assert "at least 1" in capsys.readouterr().err
