"""`gripsense clear` on the bench (no --sim): the cell's arm, camera and board, no world to ask.

The bench here is the real code path with stand-ins that run on this machine: the simulated Lite 6
(`[arm] driver = "sim"`), a RealSense recording played through pyrealsense2 (`[camera] driver =
"recording"`) and the firmware emulator behind a serial URL on the real-time clock (`[gripper]
driver = "serial"`). The recording holds one frame per capture: the table as the camera would see
it after each pick, the picked object gone. The emulator's world is not moved by the simulated arm,
so a cup there never meets a surface and never seals: these runs use the jaws (`--tools jaw`).
"""

import csv
import json
from contextlib import ExitStack
from dataclasses import replace

import numpy as np
import pytest

from clutter_testlib import resting

from gripsense.camera.recording import write_recording
from gripsense.cli import main
from gripsense.clearing import choose as ch
from gripsense.clearing.loop import _capture, _which
from gripsense.clearing.rig import ClearingRig
from gripsense.clearing.scene import ClutterScene
from gripsense.config.cell import load_cell
from gripsense.pipeline.pick import PickOptions
from gripsense.pipeline.stages import Progress

SCENE = ClutterScene(None, (resting(0, "wooden_block", 0.30, -0.045), resting(1, "bottle", 0.30, 0.04),
                            resting(2, "paper_cup", 0.245, 0.0)))


def _as_recorded(frame):
    """The frame as the recording plays it back: depth in whole millimetres."""
    return replace(frame, depth_m=(np.round(frame.depth_m * 1000.0) / 1000.0).astype(frame.depth_m.dtype))


def _table_after_each_pick(cell):
    """The camera's frames at the initial pose: the whole table, then without each object in the order
    the clearing rule takes them, down to the empty table; and that order."""
    frames, order, left = [], [], list(SCENE.objects)
    while True:
        with ExitStack() as stack:
            # a world needs an object: the empty table's is far out of the camera's view
            shown = left or [replace(SCENE.objects[0], position_m=(-0.6, 0.6, SCENE.objects[0].position_m[2]))]
            rig = ClearingRig(cell, replace(SCENE, objects=tuple(shown)), stack)
            frame, T, owner = _capture(rig, PickOptions(sim=True, quiet=True), Progress(True))
            frame = _as_recorded(frame)
            frames.append(frame)
            cands = ch.candidates(frame, T, cell)
            if not left:
                assert not cands, "the empty table shows no object"
                return frames, order
            choice = ch.choose(frame, T, cands, [], "jaw", cell.gripper.jaw(), cell.pick_area)
            k = _which(owner, choice.candidate.mask, rig)
        order.append(left.pop(k).name)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    d = tmp_path_factory.mktemp("bench")
    frames, order = _table_after_each_pick(load_cell(None))
    write_recording(frames, d / "table.db3")
    cell = d / "cell.toml"
    cell.write_text('[camera]\ndriver = "recording"\nrecording = "table.db3"\nwarmup_frames = 0\n'
                    '[gripper]\ndriver = "serial"\nport = "emu://?object=box&restock=1&time=realtime&speed=4"\n')
    return cell, order


def test_clear_on_the_bench_picks_until_its_camera_sees_an_empty_table(bench, tmp_path, capsys):
    cell, order = bench
    run = tmp_path / "run"
    assert main(["clear", "--cell", str(cell), "--tools", "jaw", "--json", "--quiet", "--run-dir", str(run)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["simulated"] is False and out["seed"] is None
    assert out["objects"] == len(SCENE.objects) == len(order)
    assert out["stopped_because"] == "the pick area is empty"
    assert out["attempts"] == out["successes"] == out["cleared"] == 3, out["attempts_list"]
    assert [f["where"] for f in out["final"]] == ["place"] * 3 and out["dropped_outside"] == 0
    # objects are told apart by where they lie: three different ones, each tried once
    assert sorted(a["object_id"] for a in out["attempts_list"]) == [0, 1, 2]
    assert {a["object"] for a in out["attempts_list"]} == {"object 1", "object 2", "object 3"}
    times = [(a["t_start_s"], a["t_end_s"]) for a in out["attempts_list"]]
    assert times[0][0] >= 0 and all(t0 < t1 for t0, t1 in times)    # wall time from the run's start
    assert out["picks_per_hour"] == pytest.approx(3600 * 3 / out["arm_time_s"])
    # each object set down at its own slot of the place area, as the simulation packs them
    places = [next(s for s in json.loads((run / f"attempt-{i:02d}" / "report.json").read_text())["plan"]
                   if s["name"] == "place")["position_m"][:2] for i in (1, 2, 3)]
    assert min(np.hypot(*np.subtract(a, b)) for i, a in enumerate(places) for b in places[i + 1:]) > 0.03
    with open(run / "summary.csv") as fh:
        assert [r["success"] for r in csv.DictReader(fh)] == ["1", "1", "1"]
    for name in ("before.png", "after.png", "attempts.png", "report.json"):
        assert (run / name).stat().st_size > 0


def test_clear_on_the_bench_refuses_simulation_options_and_bad_cells_before_moving(bench, tmp_path, capsys):
    cell, _ = bench
    for flag in (["--objects", "5"], ["--seed", "3"], ["--firmware", "native"], ["--scene", "x.json"]):
        assert main(["clear", "--cell", str(cell), "--no-run-dir", *flag]) == 2
        err = capsys.readouterr().err
        assert f"{flag[0]} describes a simulated scene: add --sim" in err and err.count("\n") == 1
    assert main(["clear", "--no-run-dir"]) == 2          # the example cell has no bench gripper
    err = capsys.readouterr().err
    assert "[gripper] needs driver = \"serial\"" in err and "--sim" in err and err.count("\n") == 1
    (tmp_path / "file").write_text("")
    assert main(["clear", "--cell", str(cell), "--run-dir", str(tmp_path / "file")]) == 2
    assert "is a file" in capsys.readouterr().err
