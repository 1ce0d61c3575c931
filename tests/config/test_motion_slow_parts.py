"""[motion] *_slow_m: how much of each slow move goes slowly; inf (the example's) keeps the whole move slow."""

import math
from importlib import resources

import pytest

from cli_testlib import assert_one_line_error, run_cli
from gripsense.config import load_cell
from gripsense.config.cell import SLOW_PART_KEYS
from gripsense.errors import ConfigError

CLEARING = resources.files("gripsense").joinpath("data/cell.clearing.toml")


def _write(tmp_path, text):
    p = tmp_path / "cell.toml"
    p.write_text(text)
    return p


def test_the_example_keeps_every_slow_move_whole_and_the_clearing_cell_sets_lengths():
    example, clearing = load_cell().motion, load_cell(CLEARING).motion
    assert all(math.isinf(getattr(example, k)) for k in SLOW_PART_KEYS)
    assert [getattr(clearing, k) for k in SLOW_PART_KEYS] == [math.inf, 0.02, 0.03, 0.02]


def test_a_file_without_the_keys_keeps_the_whole_moves_slow_and_a_file_may_set_them(tmp_path):
    assert math.isinf(load_cell(_write(tmp_path, "[motion]\nslow_speed_m_s = 0.05\n")).motion.lift_slow_m)
    cell = load_cell(_write(tmp_path, "[motion]\nlift_slow_m = 0.015\nsetdown_slow_m = 0\nretreat_slow_m = inf\n"))
    assert (cell.motion.lift_slow_m, cell.motion.setdown_slow_m, cell.motion.retreat_slow_m) == (0.015, 0.0, math.inf)


@pytest.mark.parametrize("value", ["-0.01", "0.6", "nan", "-inf", '"all"', "true"])
@pytest.mark.parametrize("key", SLOW_PART_KEYS)
def test_a_bad_slow_length_names_the_key_and_the_fix(tmp_path, key, value):
    with pytest.raises(ConfigError, match=rf"\[motion\] {key}: expected a length in metres from 0 to 0.5 .* "
                                          rf"or inf \(all of it\), got"):
        load_cell(_write(tmp_path, f"[motion]\n{key} = {value}\n"))


def test_config_check_reports_a_bad_slow_length_in_one_line(tmp_path, capsys):
    code, _, err = run_cli(capsys, "config", "check", _write(tmp_path, "[motion]\nsetdown_slow_m = -1\n"))
    assert_one_line_error(code, err, "[motion] setdown_slow_m", "from 0 to 0.5", "inf")
