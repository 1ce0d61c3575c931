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
