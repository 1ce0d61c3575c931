"""Cluttered scenes: seeded, touching, inside the pick area, and reproduced exactly by the scene file."""

import json

import mujoco
import numpy as np
import pytest

from gripsense.camera.synthetic import Placement
from gripsense.clearing.scene import (MAX_OBJECTS, generate_scene, load_scene, middle_xy, save_scene,
                                      set_object_pose)
from gripsense.config.cell import load_cell
from gripsense.errors import InputError
from gripsense.world.world import World


@pytest.fixture(scope="module")
def scene():
    return generate_scene(8, 5)


def _world(scene):
    pl = [Placement(o.spec, 0.0, 0.0) for o in scene.objects]
    w = World(pl[0], others=pl[1:], tool="parallel", tcp_pos=(0.0, -0.8, 0.6), seed=0)
    for i, o in enumerate(scene.objects):
        set_object_pose(w, i, o.T_base_object())
    mujoco.mj_forward(w.model, w.data)
    return w


def test_the_same_seed_gives_the_same_scene_and_another_seed_another(scene):
    assert generate_scene(8, 5).to_dict() == scene.to_dict()
    other = generate_scene(8, 6)
    assert [o.position_m for o in other.objects] != [o.position_m for o in scene.objects]


def test_objects_rest_inside_the_pick_area_and_touch_each_other(scene):
    cell = load_cell(None)
    assert 3 <= len(scene.objects) <= 8
    for o in scene.objects:
        x, y = middle_xy(o.T_base_object(), o.spec)
        assert cell.pick_area.x_m[0] <= x <= cell.pick_area.x_m[1]
        assert cell.pick_area.y_m[0] <= y <= cell.pick_area.y_m[1]
    w = _world(scene)
    bodies = {w._body[o.name] for o in w.objects}
    touching = [c for c in w.data.contact[:w.data.ncon]
                if w._geom_body[c.geom[0]] in bodies and w._geom_body[c.geom[1]] in bodies
                and w._geom_body[c.geom[0]] != w._geom_body[c.geom[1]]]
    assert touching, "a cluttered scene has objects touching each other"


def test_the_scene_file_reproduces_the_scene_exactly_and_it_stays_at_rest(scene, tmp_path):
    path = save_scene(scene, tmp_path / "scene.json")
    again = load_scene(path)
    assert again.to_dict() == scene.to_dict()
    w = _world(again)
    before = [w.object_pose(i)[:3, 3].copy() for i in range(len(again.objects))]
    for _ in range(300):
        mujoco.mj_step(w.model, w.data)
    moved = max(np.linalg.norm(w.object_pose(i)[:3, 3] - p) for i, p in enumerate(before))
    assert moved < 0.003, f"a loaded scene settles where it was saved (moved {moved * 1000:.1f} mm)"


@pytest.mark.parametrize("content, words", [
    (None, "does not exist"),
    ("{not json", "not readable JSON"),
    (json.dumps({"format": "other"}), "format"),
    (json.dumps({"format": "gripsense-clear-scene/1", "objects": [{"id": 0}]}), "incomplete"),
])
def test_a_bad_scene_file_gives_one_line_naming_it(tmp_path, content, words):
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError) as err:
        load_scene(path)
    assert words in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_a_quaternion_that_is_not_a_rotation_is_refused(scene, tmp_path):
    d = scene.to_dict()
    d["objects"][0]["quaternion_wxyz"] = [2.0, 0.0, 0.0, 0.0]
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(d))
    with pytest.raises(InputError, match="unit quaternion"):
        load_scene(path)


def test_too_many_objects_are_refused():
    with pytest.raises(InputError, match="--objects 11"):
        generate_scene(MAX_OBJECTS + 1, 0)


@pytest.mark.parametrize("i", [0, 7])
def test_scenes_asked_for_5_to_8_objects_on_the_clearing_cell_have_that_many(i):
    # bench clear's scenes 0 (8 objects) and 7 (6) of seed 0: the freest of 6 drop spots and one spare
    # per object left them with 4 each (what fell off a pile left the area)
    from gripsense.clearing.bench import scene_seed, scene_size
    from gripsense.clearing.scene import clearing_cell_path
    cell = load_cell(clearing_cell_path())
    n = scene_size(0, i, 5, 8)
    scene = generate_scene(n, scene_seed(0, i), cell=cell)
    assert len(scene.objects) == n, scene.notes
    for o in scene.objects:
        x, y = middle_xy(o.T_base_object(), o.spec)
        assert cell.pick_area.x_m[0] <= x <= cell.pick_area.x_m[1] and cell.pick_area.y_m[0] <= y <= cell.pick_area.y_m[1]
