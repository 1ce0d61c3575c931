"""A standing paper cup on a clearing table is gripped at its rim: the camera over it sees the rim
and the inside, not the outer wall, and the pads went 3 cm under the rim, where the finger above
them met the lip first and crushed the cup (issue 16, the clearing benchmark's seed 1 tables)."""

from contextlib import ExitStack
from functools import lru_cache

import numpy as np
import pytest

import gripsense.grasp.position as position
from gripsense.clearing import choose as ch
from gripsense.clearing.bench import _Params, _scene, scene_seed
from gripsense.clearing.loop import _capture
from gripsense.clearing.rig import ClearingRig
from gripsense.clearing.scene import clearing_cell_path
from gripsense.config.cell import load_cell
from gripsense.pipeline.perceive import perceive
from gripsense.pipeline.pick import PickOptions

SEED, SCENE = 1, 0          # the benchmark seed the rule was found on: its first table has a cup among six others


@lru_cache(maxsize=1)
def _first_capture():
    cell = load_cell(clearing_cell_path())
    scene = _scene(SCENE, _Params(SEED, 5, 8, "emulator", "realistic", None, clearing_cell_path()))
    cup = next(o for o in scene.objects if o.name == "paper_cup")
    with ExitStack() as stack:
        rig = ClearingRig(cell, scene, stack, seed=scene_seed(SEED, SCENE))
        frame, T, _ = _capture(rig, PickOptions(sim=True, seed=1, quiet=True), lambda line: None)
    cands = ch.candidates(frame, T, cell)
    cand = min(cands, key=lambda c: np.hypot(*(c.middle_xy - np.asarray(cup.position_m[:2]))))
    return cell, frame, T, cand, cup


def _grasp():
    cell, frame, T, cand, _ = _first_capture()
    return perceive(frame, T, {}, mask=cand.mask, jaw=cell.gripper.jaw())


def test_the_cup_among_neighbours_is_gripped_with_its_lip_on_the_pads():
    cell, _, _, cand, cup = _first_capture()
    assert cup.rest == "upright", cup.rest
    assert np.hypot(*(cand.middle_xy - np.asarray(cup.position_m[:2]))) < 0.025, (cand.middle_xy, cup.position_m)
    p = _grasp()
    assert p.tool == "parallel"
    assert "under_rim" in p.grasp_info["adjustments"]
    pads_top = p.grasp.position_m[2] + 0.5 * cell.gripper.jaw().pad_height_m
    rim = cand.top_z_m             # the rim as the cloud has it (the bench's height errors in it)
    assert rim <= pads_top <= rim + 0.006, f"pads' top {pads_top:.4f} m against the rim's {rim:.4f} m"


def test_the_width_profile_alone_reads_no_rim_on_this_cloud(monkeypatch):
    # what the open-top rule adds: without it the profile (the inner wall's) finds no flare, and the
    # pads go 35 mm under the rim as before
    monkeypatch.setattr(position, "_open_from_above", lambda cloud, axes: False)
    p = _grasp()
    assert "under_rim" not in p.grasp_info["adjustments"]
    assert p.grasp.position_m[2] < _first_capture()[4].spec.height_m - 0.025


@pytest.mark.parametrize("name", ["bottle", "box", "ball"])
def test_closed_objects_are_not_open_from_above(name):
    from gripsense.camera.synthetic import scene_camera
    f = scene_camera(name, seed=5).capture()
    p = perceive(f, f.truth.T_base_camera, {})
    if p.tool == "parallel":
        assert "under_rim" not in p.grasp_info["adjustments"]
    down = np.diag([1.0, -1.0, -1.0])                 # the TCP's axes, approaching straight down
    assert not position._open_from_above(p.cloud, down)
