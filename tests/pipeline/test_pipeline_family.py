"""Family objects in the pick and the experiment (issue 12): `family` / `family:GROUP` names, the
seeded draw of object and rest pose, the rest pose reaching the MuJoCo world, a lying cylinder
picked end to end, the per-group table, and trials.csv compatibility with files of before."""

import csv
import json
import math

import numpy as np
import pytest

from gripsense.cli import main
from gripsense.errors import GripsenseError
from gripsense.pipeline import experiment
from gripsense.pipeline.experiment import CSV_COLUMNS, Trial, run_experiment
from gripsense.pipeline.scenario import check_object, draw_scenario, family_groups
from gripsense.pipeline.world_rig import axis_elevation_rad

AREA = ((0.22, 0.33), (-0.10, 0.10))


def _first(name, rest, fits=lambda spec: True):
    """The first seed whose draw of `name` rests `rest` (and `fits`)."""
    for seed in range(200):
        sc = draw_scenario(name, seed, AREA)
        if sc.rest == rest and fits(sc.spec):
            return seed, sc
    raise AssertionError(f"no {rest} draw of {name}")


def test_family_draw_is_reproducible_from_name_and_seed():
    a, b = draw_scenario("family", 7, AREA), draw_scenario("family", 7, AREA)
    assert a == b and a.object.startswith("family:") and a.drawn is not None
    assert a.spec == b.spec and a.spec.family and a.spec.mass_kg == a.mass_kg and a.spec.friction_mu == a.mu
    assert json.loads(json.dumps(a.to_dict())) == a.to_dict()          # the scenario is plain JSON
    groups = {draw_scenario("family", s, AREA).object for s in range(40)}
    assert len(groups) > 5 and groups <= {f"family:{g}" for g in family_groups()}
    one = draw_scenario("family:cup", 3, AREA)
    assert one.object == "family:cup" and one.spec.shape == "frustum"
    # the catalogue's draw is unchanged by the new fields
    cat = draw_scenario("bottle", 3, AREA)
    assert cat.drawn is None and cat.rest == "upright" and cat.tilt_rad == 0.0


def test_rests_are_those_the_shape_allows_and_never_tilted():
    for s in range(60):
        sc = draw_scenario("family", s, AREA)
        assert sc.rest in ("upright", "lying", "inverted") and sc.tilt_rad == 0.0
        if sc.spec.shape == "sphere":
            assert sc.rest == "upright"
    assert "box_tilted" not in family_groups()
    assert {draw_scenario("family:cylinder", s, AREA).rest for s in range(20)} == {"upright", "lying"}


def test_bad_names_are_one_line_errors(capsys):
    for bad in ("famly", "family:nope", "teapot"):
        with pytest.raises(GripsenseError, match="choose one of ball, .*family:GROUP with GROUP one of box"):
            check_object(bad)
    assert main(["experiment", "--objects", "family:nope", "--physics", "mujoco", "--trials-per-object", "1",
                 "--out", "/tmp/never-family"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown object 'family:nope'" in err and "cube_small" in err
    assert main(["experiment", "--objects", "family", "--physics", "vertical", "--trials-per-object", "1",
                 "--out", "/tmp/never-family"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "need --physics mujoco" in err
    assert main(["pick", "--sim", "--object", "family:box", "--physics", "vertical", "--no-run-dir"]) == 2
    assert "need --physics mujoco" in capsys.readouterr().err


def test_the_help_names_every_group(capsys):
    with pytest.raises(SystemExit):
        main(["experiment", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for g in family_groups():
        assert g in text


def test_the_rest_pose_reaches_the_world():
    from contextlib import ExitStack

    from gripsense.config.cell import load_cell
    from gripsense.pipeline.world_rig import WorldRig
    cell = load_cell(None)
    for rest in ("lying", "inverted"):
        name = "family:cylinder" if rest == "lying" else "family:cup"
        _, sc = _first(name, rest)
        with ExitStack() as stack:
            rig = WorldRig(cell, sc, stack)
            assert rig.placement.rest == rest
            T = rig.world.object_pose()
            T[2, 3] -= rig.world.table_z_m          # the bench's table height error, hidden from the host
            assert np.allclose(T, rig.placement.T_base_object, atol=1e-6)
            want = {"lying": 0.0, "inverted": -90.0}[rest]
            if sc.spec.shape == "frustum" and rest == "lying":
                want = None
            if want is not None:
                assert math.degrees(axis_elevation_rad(T)) == pytest.approx(want, abs=1e-3)
            assert rig.spec.family == sc.spec.family and rig.spec.mass_kg == sc.mass_kg


def test_a_lying_cylinder_trial_runs_end_to_end_on_mujoco():
    from gripsense.pipeline.pick import PickOptions, run_pick
    # one the jaws can take (a 9.5 cm one is "cannot pick" before the world is touched)
    seed, sc = _first("family:cylinder", "lying", lambda spec: 2 * spec.radius_m < 0.08)
    r = run_pick(PickOptions(sim=True, object="family:cylinder", seed=seed, quiet=True, physics="mujoco"))
    o = r.outcome
    assert o["scenario"]["rest"] == "lying" and o["scenario"]["drawn"]["family"] == "cylinder"
    assert o["physics"] == "mujoco" and "place_error_m" in o
    assert r.success or r.failure_reason                 # an outcome either way: not that it succeeds
    if r.tool is not None and o.get("lifted"):
        assert o["rest"]["start"] == "lying" and o["rest"]["start_axis_elevation_deg"] == pytest.approx(0.0, abs=1e-3)


def _fake_trial(job):
    sc = draw_scenario(job.object, job.seed, AREA)
    ok = job.seed % 2 == 0
    return Trial(job.object, job.seed, ok, "parallel", None if ok else "no grasp", 0, 0, 0.1,
                 None if ok else "no_grasp", group=sc.object, rest=sc.rest, tilt_deg=round(math.degrees(sc.tilt_rad), 3),
                 mass_kg=round(sc.mass_kg, 5), mu=round(sc.mu, 4), spec=json.dumps(sc.drawn, sort_keys=True))


def test_family_trials_are_tabled_per_group_and_recorded_in_trials_csv(tmp_path, monkeypatch):
    monkeypatch.setattr(experiment, "_run_trial", _fake_trial)
    r = run_experiment(12, ["family", "box"], seed=1, out_dir=tmp_path, physics="mujoco")
    rows_table = [k for k in r.per_object if k != "box"]
    assert rows_table and all(k.startswith("family:") for k in rows_table) and "box" in r.per_object
    assert sum(v["trials"] for v in r.per_object.values()) == 24
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    header = next(csv.reader(open(tmp_path / "trials.csv")))
    assert header[:len(CSV_COLUMNS)] == CSV_COLUMNS                 # the old columns first, in their order
    fam = [row for row in rows if row["object"] == "family"]
    sc = draw_scenario("family", int(fam[0]["seed"]), AREA)
    assert fam[0]["group"] == sc.object and fam[0]["rest"] == sc.rest and fam[0]["physics"] == "mujoco"
    assert json.loads(fam[0]["spec"]) == sc.drawn and float(fam[0]["mass_kg"]) == pytest.approx(sc.mass_kg, abs=1e-5)
    assert "family:" in (tmp_path / "table.txt").read_text()
    # --resume on the MuJoCo world now that the physics is recorded; and it reads the groups back
    (tmp_path / "trials.csv").write_text("".join(open(tmp_path / "trials.csv").readlines()[:5]))
    again = run_experiment(12, ["family", "box"], seed=1, out_dir=tmp_path, physics="mujoco", resume=True)
    assert again.resumed == 4 and again.per_object == r.per_object and again.trials == r.trials
    with pytest.raises(experiment.InputError, match="physics mujoco, this run asks vertical"):
        run_experiment(12, ["box"], seed=1, out_dir=tmp_path, resume=True, physics="vertical")


def test_resume_reads_a_trials_csv_of_before_the_new_columns(tmp_path, monkeypatch):
    monkeypatch.setattr(experiment, "_run_trial", _fake_trial)
    old = [CSV_COLUMNS, ["box", "0", "1", "vacuum", "0", "0", "0.1", "", "", "realistic", "1", "emulator"]]
    with open(tmp_path / "trials.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(old)
    r = run_experiment(2, ["box"], seed=0, out_dir=tmp_path, resume=True, physics="vertical")
    assert r.resumed == 1 and [t.seed for t in r.trials] == [0, 1] and r.per_object["box"]["trials"] == 2
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert rows[0]["physics"] == "vertical" and rows[0]["group"] == "box" and rows[0]["rest"] == ""
    with pytest.raises(experiment.InputError, match="physics vertical, this run asks mujoco"):
        run_experiment(2, ["box"], seed=0, out_dir=tmp_path, resume=True, physics="mujoco")
