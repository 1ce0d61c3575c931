"""The emulator's commands: device info/record, slip analyze/plot, and their one-line errors."""

import json

import pytest

from gripsense.cli import main
from gripsense.protocol import generated as g
from gripsense.protocol.link import GripperLink
from gripsense.slip.analyze import Trace, analyze, read_trace, write_trace
from gripsense.slip.record import record


@pytest.fixture(scope="module")
def bottle_trace(tmp_path_factory):
    """A recorded grip of a slippery bottle: close, hold, lift (slips, compensated)."""
    path = tmp_path_factory.mktemp("trace") / "bottle.csv"
    with GripperLink.open("emu://?object=bottle&seed=11&mu=0.3&mass=0.35") as link:
        link.config_set("closing_speed_cdeg_per_s", 6000)
        link.grip_close()
        assert link.port.run_until(lambda b: b.core.state == g.GripState.HOLDING, 3.0)

        def lift_soon(board, t_lift=link.port.board.t + 300):
            return board.t >= t_lift
        link.port.run_until(lift_soon, 1.0)
        link.grip_lift()
        trace = record(link, 1.5)                         # stepped clock: record() advances it
        assert link.config_get("telemetry_rate_hz") == 100   # restored after recording at 1 kHz
    write_trace(path, trace)
    return path


def test_record_writes_the_analyzable_format(bottle_trace):
    trace = read_trace(bottle_trace)
    assert len(trace.t_s) == 1500 and trace.period_s == pytest.approx(0.001)
    assert trace.phase[0] == "lift" and "compensating" in trace.phase


def test_slip_analyze_json_reports_the_slip(bottle_trace, capsys):
    assert main(["slip", "analyze", str(bottle_trace), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["determinants"] and out["slip_events"]
    assert all(set(e) >= {"t_s"} for e in out["slip_events"])
    assert main(["slip", "analyze", str(bottle_trace), "--json", "--threshold-micro", "1000000"]) == 0
    assert json.loads(capsys.readouterr().out)["slip_events"] == []


def test_analyze_uses_first_hold_row_and_the_lift_rule():
    base = [0.5, 0.4, 0.3, 0.2, 0.5, 0.4, 0.3, 0.2]
    rows, phases = [], []
    for i in range(400):
        if i < 100:
            rows.append([0.0] * 8)
            phases.append("closing")
            continue
        k = max(0, i - 200) / 64
        rows.append([base[j] * (1 - k % 1) + base[(j + 1) % 8] * (k % 1) for j in range(8)])
        phases.append("lift" if i == 200 else "hold")
    trace = Trace([i / 1000 for i in range(400)], rows, phases)
    res = analyze(trace)
    assert res.reference_t_s == pytest.approx(0.100)
    ignored = [d for d in res.determinants if d["ignored"]]
    # the lift row's sample and the next ones, ignore_after_lift x correlation_window = 24 samples
    assert len(ignored) >= 3 and all(d["t_s"] >= 0.2 for d in ignored[:3])
    assert res.slip_events and res.slip_events[0]["t_s"] == pytest.approx(0.224)


def test_slip_plot_writes_a_png(bottle_trace, tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["slip", "plot", str(bottle_trace), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_device_info_json_over_emu(capsys):
    assert main(["device", "info", "--port", "emu://?object=ball", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["board"] == "emulator" and info["schema_hash"] == f"{g.SCHEMA_HASH:08x}"
    assert info["sample_rate_hz"] == 1000 and "simulated" in info["build_options"]


@pytest.mark.parametrize("argv,needle", [
    (["slip", "analyze", "/nonexistent/trace.csv"], "cannot read trace"),
    (["device", "info", "--port", "emu://?object=ball&mu=9"], "mu=9"),
    (["device", "record", "--port", "emu://", "--seconds", "0", "-o", "x.csv"], "--seconds"),
    (["emulate", "--pty", "--mu", "-1"], "--mu"),
])
def test_bad_input_is_one_line(argv, needle, capsys):
    code = main(argv)
    err = capsys.readouterr().err
    assert code != 0 and needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_trace_header_is_named(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,a,b\n0,1,2\n")
    assert main(["slip", "analyze", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "lacks columns" in err and "t_s" in err
