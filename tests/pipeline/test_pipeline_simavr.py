"""One pick through the real AVR image in simavr (`gripsense pick --sim --firmware simavr`)."""

import json

import pytest

from gripsense.cli import main


@pytest.mark.hil
def test_pick_through_the_avr_image_places_the_bottle(capsys):
    code = main(["pick", "--sim", "--firmware", "simavr", "--object", "bottle", "--seed", "5", "--json",
                 "--no-run-dir"])
    r = json.loads(capsys.readouterr().out)
    assert code == 0, r["failure_reason"]
    kinds = [e["kind"] for e in r["events"]]
    assert kinds[0] == "contact" and "lifted" in kinds and kinds[-1] == "released"
    assert "compensation_applied" in kinds        # the firmware's own compensation, on the simulated MCU
    assert not r["outcome"]["dropped"] and not r["outcome"]["crushed"]


@pytest.mark.hil
def test_the_avr_image_on_the_mujoco_world_seals_carries_and_places_the_box(tmp_path):
    """`--firmware simavr --physics mujoco`: the AVR image reads the world's pressure channel
    (the arm's pump, the world's cup) and the arm carries the box in the same clock (~25 s here)."""
    import csv

    from gripsense.pipeline.pick import PickOptions, run_pick
    r = run_pick(PickOptions(sim=True, object="box", seed=2, firmware="simavr", physics="mujoco",
                             run_dir=str(tmp_path)))
    assert r.success, r.failure_reason
    assert r.tool == "vacuum"
    o = r.outcome
    assert o["physics"] == "mujoco" and o["world"]["ok"] and o["lifted"] and not o["dropped"]
    assert o["place_error_m"] < 0.01 and o["final_tilt_deg"] < 2.0
    kinds = [e["kind"] for e in r.events]
    assert kinds[0] == "vacuum_sealed"              # decided by the firmware on the simulated MCU
    # the board's telemetry shows the world's cup: about -80 kPa while carried, ~0 before
    rows = list(csv.DictReader(open(tmp_path / "pressure.csv")))
    pa = [float(row["vacuum_pressure_pa"]) for row in rows]
    assert abs(pa[0]) < 1000 and min(pa) < -60_000
