"""Cell file loading: the shipped example is valid, and bad files fail naming the key and what is allowed."""

import pytest

from gripsense.config import example_cell_text, load_cell
from gripsense.errors import ConfigError


def _write(tmp_path, text):
    p = tmp_path / "cell.toml"
    p.write_text(text)
    return p


def test_example_cell_loads_with_its_documented_defaults():
    cell = load_cell()
    assert cell.arm.driver == "sim"
    assert set(cell.tools) == {"parallel", "vacuum"}
    assert cell.pick_area.x_m == (0.22, 0.33) and cell.pick_area.y_m == (-0.09, 0.09)
    assert cell.thresholds.contact_threshold_n == 0.4
    assert cell.vacuum.seal_kpa == -60.0


def test_partial_file_takes_defaults_and_resolves_calibration_paths(tmp_path):
    p = _write(tmp_path, '[arm]\ndriver = "xarm"\naddress = "127.0.0.1"\n[calibration]\nhand_eye = "he.json"\n')
    cell = load_cell(p)
    assert cell.arm.driver == "xarm" and cell.arm.address == "127.0.0.1"
    assert cell.calibration.hand_eye == tmp_path / "he.json"
    assert cell.calibration.fsr is None
    assert cell.workspace.x_m == (0.10, 0.45)


@pytest.mark.parametrize("text, message", [
    ('[arm]\ndriver = "ur5"\n', r"\[arm\] driver: 'ur5' is not allowed; use one of 'sim', 'xarm'"),
    ('[arm]\nspeed_m_s = 2.0\n', r"\[arm\] speed_m_s: 2.0 is out of range"),
    ('[arm]\nspeed = 0.1\n', r"\[arm\] has unknown key 'speed'; allowed: "),
    ('[workspace]\nx_m = [0.4, 0.1]\n', r"\[workspace\] x_m: expected \[min, max\] with min < max"),
    ('[workspace]\nz_m = [-0.1, 0.4]\n', r"below the table"),
    ('[pick_area]\nx_m = [0.2, 0.9]\n', r"\[pick_area\] x_m: .* reaches outside the workspace"),
    ('[tools.parallel]\ntcp_offset_m = [0, 0]\n', r"\[tools.parallel\] tcp_offset_m: expected a list of 3 numbers"),
    ('[camera]\nwidth = "640"\n', r"\[camera\] width: expected an integer"),
    ('[gripper]\ndriver = "serial"\n', r"needs the gripper board's serial port"),
    ('[robot]\n', r"unknown section \[robot\]"),
    ('[place]\nmore_positions_m = [0.2, -0.2, 0.0]\n', r"\[place\] more_positions_m: expected a list of \[x, y, z\] positions"),
    ('[place]\nmore_positions_m = [[0.2, -0.9, 0.0]]\n', r"\[place\] more_positions_m: .* is outside the workspace box"),
    ('[arm\n', r"not valid TOML"),
    ('[thresholds]\ncontact_threshold_n = 6.0\n', r"\[thresholds\] contact_threshold_n: 6.0 is out of range; allowed >= 0.05 and <= 5.0"),
    ('[gripper]\nopen_container_max_force_n = 0.8\n[thresholds]\ncontact_threshold_n = 1.0\n',
     r"contact_threshold_n: 1.0 N must be below the gripper's force limits \(0.8 N\)"),
    ('[gripper]\nfirst_grip_threshold_n = 0.2\n', r"\[gripper\] first_grip_threshold_n: 0.2 N must lie from \[thresholds\] contact_threshold_n"),
    ('[gripper]\nfirst_grip_threshold_n = 3.0\nmax_grip_force_n = 2.0\n', r"first_grip_threshold_n: 3.0 N must lie .* below max_grip_force_n"),
])
def test_bad_values_name_the_key_and_the_fix(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_cell(_write(tmp_path, text))


def test_missing_file_says_how_to_get_one(tmp_path):
    with pytest.raises(ConfigError, match="cell file not found; copy"):
        load_cell(tmp_path / "nope.toml")


def test_example_text_is_the_packaged_file(tmp_path):
    cell = load_cell(_write(tmp_path, example_cell_text()))
    assert cell.motion.pregrasp_offset_m == load_cell().motion.pregrasp_offset_m


def test_partial_tool_tables_default_to_that_tools_example_values(tmp_path):
    cell = load_cell(_write(tmp_path, "[tools.vacuum]\ntcp_offset_m = [0.0, 0.0, 0.12]\n"))
    assert set(cell.tools) == {"vacuum"}  # a [tools] section replaces the example's tools
    assert cell.tools["vacuum"].tcp_offset_m == (0.0, 0.0, 0.12)
    assert cell.tools["vacuum"].mass_kg == load_cell().tools["vacuum"].mass_kg
