"""The held-out suite's MuJoCo renderer: depth, masks and open containers where the geometry says."""

import numpy as np
import pytest

from gripsense.camera.frame import D435I_COLOR_640X480 as K
from gripsense.evaluation.meshes import mesh_volume, revolve
from gripsense.evaluation.render import build_scene, render, render_true
from gripsense.evaluation.suite import Placed, Scene, catalogue, initial_camera_pose


def _scene(name, x, y, yaw, noise=1.0, seed=0):
    return Scene("test", "test", 0, Placed(catalogue()[name], x, y, yaw), (), initial_camera_pose(), noise, seed)


def _project(T_base_camera, p):
    q = T_base_camera[:3, :3].T @ (np.asarray(p, float) - T_base_camera[:3, 3])
    return np.array([K.fx * q[0] / q[2] + K.cx, K.fy * q[1] / q[2] + K.cy]), q[2]


def test_box_top_at_its_depth_and_its_mask_where_the_pose_puts_it():
    T = initial_camera_pose()
    x, y, yaw = 0.30, 0.04, np.radians(30)
    s = _scene("box", x, y, yaw)
    depth, owner, _, _ = render_true(build_scene([(s.target.spec, s.target.T_base_object, 0)]), T, K)
    (u, v), z_top = _project(T, [x, y, 0.06])
    # The box's top centre: the depth there is the camera's height above the top.
    assert depth[int(round(v)), int(round(u))] == pytest.approx(z_top, abs=1e-5)
    top = (owner == 1) & (np.abs(depth - z_top) < 2e-4)   # near-level top: depth varies < 0.2 mm across it
    vv, uu = np.nonzero(top)
    assert np.hypot(uu.mean() - u, vv.mean() - v) < 1.0
    # Area: the 12 x 9 cm top at that depth; orientation: its long side along the yaw.
    scale = K.fx / z_top
    assert top.sum() == pytest.approx(0.12 * 0.09 * scale ** 2, rel=0.03)
    cov = np.cov(np.stack([uu, vv]))
    evals, evecs = np.linalg.eigh(cov)
    major_px = evecs[:, 1]
    major_base = T[:3, :3] @ np.array([major_px[0], major_px[1], 0.0])
    angle = np.degrees(np.arctan2(major_base[1], major_base[0]))
    assert min(abs(angle - 30) % 180, 180 - abs(angle - 30) % 180) < 2.0
    assert not owner[0, 0] and depth[0, 0] > 0          # the corner sees the table


def test_open_cup_floor_is_seen_from_above():
    T = initial_camera_pose()
    s = _scene("paper_cup", T[0, 3], T[1, 3], 0.0)
    depth, owner, _, _ = render_true(build_scene([(s.target.spec, s.target.T_base_object, 0)]), T, K)
    (u, v), z_floor = _project(T, [T[0, 3], T[1, 3], 0.006])
    # The ray down the middle meets the cup's floor, 6 mm above the table, not the rim or the table.
    assert owner[int(v), int(u)] == 1
    assert depth[int(v), int(u)] == pytest.approx(z_floor, abs=1e-5)
    # The inside wall is seen too: the cup's pixels span depths from the rim to the floor.
    d = depth[owner == 1]
    assert d.min() == pytest.approx(T[2, 3] - 0.095, abs=1e-3) and d.max() == pytest.approx(z_floor, abs=1e-3)


def test_frame_has_the_sensor_noise_and_the_truth():
    s = _scene("box", 0.27, 0.0, 0.0, noise=2.0, seed=3)
    r = render(s)
    f = r.frame
    assert f.color_rgb.dtype == np.uint8 and f.depth_m.dtype == np.float32
    assert f.truth.object_name == "box" and f.truth.mask.sum() > 1000
    both = (f.depth_m > 0) & (r.depth_true_m > 0) & f.truth.mask
    err = f.depth_m[both] - r.depth_true_m[both]
    stereo = np.abs(err) < 0.01                   # beyond 1 cm: the model's stray points and flying pixels
    assert 0.001 < np.std(err[stereo]) < 0.004    # about 2 mm RMS with 1 mm quantisation
    assert 0.0 < (~stereo).mean() < 0.02
    again = render(s)
    assert np.array_equal(again.frame.depth_m, f.depth_m)     # seeded


def test_revolved_mesh_is_closed_and_outward():
    cup = revolve([(0, 0), (0.03, 0), (0.03, 0.05), (0.029, 0.05), (0.029, 0.001), (0, 0.001)])
    assert mesh_volume(cup) > 0
    outer = np.pi * 0.03 ** 2 * 0.05
    inner = np.pi * 0.029 ** 2 * 0.049
    polygon = 48 / (2 * np.pi) * np.sin(2 * np.pi / 48)     # a 48-gon's area against its circle's
    assert mesh_volume(cup) == pytest.approx((outer - inner) * polygon, rel=1e-6)
