"""[gripper] compensation_holdoff_s: how long the board ignores slip decisions after a compensation."""

from importlib import resources

import pytest

from cli_testlib import assert_one_line_error, run_cli
from gripsense.config import load_cell
from gripsense.errors import ConfigError

CLEARING = resources.files("gripsense").joinpath("data/cell.clearing.toml")


def _write(tmp_path, text):
    p = tmp_path / "cell.toml"
    p.write_text(text)
    return p


def test_the_example_keeps_the_papers_hold_off_and_the_clearing_cell_shortens_it(tmp_path):
    assert load_cell().gripper.compensation_holdoff_s == 1.5
    assert load_cell(CLEARING).gripper.compensation_holdoff_s == 0.3
    assert load_cell(_write(tmp_path, "[gripper]\ndriver = \"emulator\"\n")).gripper.compensation_holdoff_s == 1.5


@pytest.mark.parametrize("value", ["-0.1", "10.5", "nan", '"short"', "true"])
def test_a_bad_hold_off_names_the_key(tmp_path, value):
    with pytest.raises(ConfigError, match=r"\[gripper\] compensation_holdoff_s"):
        load_cell(_write(tmp_path, f"[gripper]\ncompensation_holdoff_s = {value}\n"))


def test_config_check_reports_a_bad_hold_off_in_one_line(tmp_path, capsys):
    code, _, err = run_cli(capsys, "config", "check", _write(tmp_path, "[gripper]\ncompensation_holdoff_s = 11\n"))
    assert_one_line_error(code, err, "[gripper] compensation_holdoff_s", "out of range")
