"""The arm, config and calibrate commands: JSON outputs, one-line errors, files written."""

import json

import numpy as np
import pytest

from gripsense.cli import main
from gripsense.emulator import actuator


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_config_check_and_example(capsys, tmp_path):
    code, out, _ = _run(capsys, "config", "example")
    assert code == 0 and "[workspace]" in out
    p = tmp_path / "cell.toml"
    p.write_text(out)
    code, out, _ = _run(capsys, "config", "check", str(p), "--json")
    assert code == 0 and json.loads(out)["arm"]["driver"] == "sim"
    p.write_text('[arm]\ndriver = "kuka"\n')
    code, out, err = _run(capsys, "config", "check", str(p))
    assert code == 2 and err.count("\n") == 1 and "driver: 'kuka' is not allowed" in err


def test_plan_pick_json_and_refusal(capsys, tmp_path):
    code, out, _ = _run(capsys, "arm", "plan-pick", "--grasp", "0.28", "0.05", "0.03", "0", "1", "0", "0",
                        "--simulate", "--json", "--plot", str(tmp_path / "plan.png"))
    data = json.loads(out)
    assert code == 0
    assert [s["name"] for s in data["steps"]] == ["initial", "waypoint", "pre-grasp", "grasp", "lift", "transfer",
                                                   "place", "retreat", "initial"]
    assert data["simulation"]["outcome"] == "placed"
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    code, out, err = _run(capsys, "arm", "plan-pick", "--grasp-xarm", "420", "0", "30", "180", "0", "0")
    assert code == 2 and "'grasp'" in err and "outside the pick area" in err and err.count("\n") == 1


def test_arm_move_refuses_outside_the_workspace(capsys):
    code, _, err = _run(capsys, "arm", "move", "700", "0", "100", "180", "0", "0")
    assert code == 2 and "outside the workspace box" in err


def test_fk_ik_commands_agree(capsys):
    code, out, _ = _run(capsys, "arm", "ik", "300", "50", "120", "180", "0", "20", "--json")
    joints = json.loads(out)["joints_deg"]
    code, out, _ = _run(capsys, "arm", "fk", *map(str, joints), "--json")
    np.testing.assert_allclose(json.loads(out)["xarm"], [300, 50, 120, 180, 0, 20], atol=1e-2)


def test_arm_status_on_an_unreachable_controller_is_one_line(capsys, tmp_path):
    p = tmp_path / "cell.toml"
    p.write_text('[arm]\ndriver = "xarm"\naddress = "127.0.0.1"\n')
    code, out, err = _run(capsys, "arm", "status", "--cell", str(p), "--json")
    assert code == 3 and out == "" and err.count("\n") == 1
    assert "cannot reach the Lite 6 controller at 127.0.0.1" in err


def test_hand_eye_capture_and_solve_commands(capsys, tmp_path):
    from gripsense.camera.mount import DEFAULT_T_FLANGE_CAMERA
    d = tmp_path / "he"
    code, out, _ = _run(capsys, "calibrate", "hand-eye", "capture", "--dir", str(d), "--sim", "--count", "10", "--json")
    assert code == 0 and json.loads(out)["captures"] == 10
    code, out, _ = _run(capsys, "calibrate", "hand-eye", "solve", "--dir", str(d), "--json",
                        "--plot", str(tmp_path / "he.png"))
    assert (tmp_path / "he.png").stat().st_size > 5_000
    data = json.loads(out)
    T = np.array(data["T_flange_camera"])
    assert np.linalg.norm(T[:3, 3] - DEFAULT_T_FLANGE_CAMERA[:3, 3]) < 1e-3
    assert {"method", "residual_mm", "residual_deg"} <= set(data)
    assert (d / "hand_eye.json").exists()
    code, _, err = _run(capsys, "calibrate", "hand-eye", "capture", "--dir", str(d), "--sim")
    assert code == 2 and "not empty" in err


def test_fsr_offline_fit_written_to_the_emulated_board(capsys, tmp_path):
    samples = tmp_path / "samples.json"
    k = 8000.0  # a linear FSR: F = k G with the 4.7 kOhm divider
    rows = []
    for grams in (0, 50, 100, 200, 500, 1000):
        f = grams / 1000 * 9.80665
        x = 4700.0 * f / k
        rows.append({"grams": grams, "adc_counts": 1024 * x / (1 + x) - 0.5})
    samples.write_text(json.dumps({"sensors": [{"channel": 1, "samples": rows}]}))
    eeprom = tmp_path / "eeprom.json"
    out_file = tmp_path / "fsr.json"
    code, out, _ = _run(capsys, "calibrate", "fsr", "--samples", str(samples), "--port", f"emu://?eeprom={eeprom}",
                        "--out", str(out_file), "--json", "--plot", str(tmp_path / "fsr.png"))
    data = json.loads(out)
    assert (tmp_path / "fsr.png").stat().st_size > 5_000
    assert code == 0 and data["written_to_firmware"] and data["sensors"][0]["chosen"] == "linear"
    assert data["sensors"][0]["fits"]["linear"]["params"]["k_n_per_s"] == pytest.approx(k, rel=1e-6)
    # config_save put the table in the emulated EEPROM: a new session reads it back.
    from gripsense.protocol.link import GripperLink
    with GripperLink.open(f"emu://?eeprom={eeprom}") as link:
        assert link.fsr_calibration_get(1) == (data["sensors"][0]["table"]["adc_counts"],
                                               data["sensors"][0]["table"]["force_mn"])


def test_fsr_needs_a_port_or_samples(capsys):
    code, _, err = _run(capsys, "calibrate", "fsr")
    assert code == 2 and "--port PORT" in err


def test_servo_command_with_scripted_answers_applies_the_angles(capsys, tmp_path):
    pulses = [550, 700, 850, 1000, 1150, 1300, 1450, 1600]
    answers = tmp_path / "answers.txt"
    answers.write_text("\n".join(f"{actuator.gap_m(actuator.pulse_to_angle_rad(p)) * 1000:.2f}" for p in pulses) + "\n")
    eeprom = tmp_path / "eeprom.json"
    code, out, _ = _run(capsys, "calibrate", "servo", "--port", f"emu://?eeprom={eeprom}&present=0",
                        "--pulses", *map(str, pulses), "--answers", str(answers), "--apply", "--open-gap-mm", "90",
                        "--out", str(tmp_path / "servo.json"), "--json", "--plot", str(tmp_path / "servo.png"))
    assert (tmp_path / "servo.png").stat().st_size > 5_000
    data = json.loads(out)
    assert code == 0 and data["applied"] and data["gap_model"]["kind"] == "crank"
    from gripsense.protocol.link import GripperLink
    with GripperLink.open(f"emu://?eeprom={eeprom}") as link:
        assert link.config_get("open_angle_cdeg") == data["firmware"]["open_angle_cdeg"]
        assert link.config_get("max_servo_angle_cdeg") == data["firmware"]["max_servo_angle_cdeg"]
    opened = actuator.gap_m(np.radians(data["firmware"]["open_angle_cdeg"] / 100))
    assert opened == pytest.approx(0.090, abs=5e-4)


def test_bench_arm_small_run(capsys):
    code, out, _ = _run(capsys, "bench", "arm", "--ik-samples", "5", "--plan-trials", "1", "--hand-eye-trials", "0",
                        "--json")
    data = json.loads(out)
    assert code == 0 and data["ik"]["samples"] == 5
    assert data["plan"]["parallel"]["placed"] == 1 and data["plan"]["vacuum"]["placed"] == 1
