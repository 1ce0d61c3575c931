"""The jaw grasp on clouds with the errors of a real camera: stray points, a leaning box, objects too wide."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view
from gripsense.grasp.fit import JawGeometry, narrowest, width_across
from gripsense.grasp.annotate import top_down_quaternion
from gripsense.grasp.predict import finish_grasp, predict_grasp
from gripsense.grasp.rotations import to_rotation
from gripsense.objects import get_object
from gripsense.pipeline.perceive import perceive


def _box_surface(size, R=np.eye(3), t=np.zeros(3), spacing=0.002, noise=0.0, seed=0):
    """Points on the faces of a box (local frame: base centre at the origin), those facing +z after R."""
    rng = np.random.default_rng(seed)
    sx, sy, sz = size
    faces = []
    for axis, half in ((0, sx / 2), (1, sy / 2), (2, sz)):
        for sign in (-1, 1):
            if axis == 2 and sign < 0:
                continue
            other = [a for a in range(3) if a != axis]
            lo = [-sx / 2, -sy / 2, 0.0]
            hi = [sx / 2, sy / 2, sz]
            g = np.meshgrid(*(np.arange(lo[a], hi[a], spacing) for a in other))
            pts = np.zeros((g[0].size, 3))
            pts[:, other[0]], pts[:, other[1]] = g[0].ravel(), g[1].ravel()
            pts[:, axis] = half if axis < 2 else sz
            if axis < 2:
                pts[:, axis] *= sign
            n = np.zeros(3)
            n[axis] = sign
            if (R @ n)[2] > 0.05:          # seen from above
                faces.append(pts)
    pts = np.vstack(faces) @ R.T + t
    return pts + rng.normal(0, noise, pts.shape) * [0, 0, 1]


def test_leaning_box_is_gripped_square_and_at_its_centre():
    tilt = np.radians(15)
    R = Rotation.from_euler("zy", [0.6, tilt]).as_matrix()
    size = (0.12, 0.09, 0.06)
    corners = np.array([[a * size[0] / 2, b * size[1] / 2, c * size[2]] for a in (-1, 1) for b in (-1, 1) for c in (0, 1)])
    t = np.array([0.28, 0.0, -(corners @ R.T)[:, 2].min()])
    cloud = _box_surface(size, R, t, noise=0.001)
    g = predict_grasp(cloud, "pca")
    axes = to_rotation(g.quaternion_wxyz).as_matrix()
    top_normal = R[:, 2]
    assert "tilt" in g.adjustments
    assert np.degrees(np.arccos(-axes[:, 2] @ top_normal)) < 3.0        # approach along the leaning top's normal
    assert abs(axes[:, 1] @ R[:, 0]) < np.sin(np.radians(5))            # closing across the 9 cm side, square to it
    centre = R @ [0, 0, size[2] / 2] + t
    off = g.position_m - centre
    off -= (off @ axes[:, 2]) * axes[:, 2]
    assert np.linalg.norm(off) < 0.004


def test_a_level_box_is_not_tilted_and_stray_points_do_not_lift_the_grasp():
    cloud = _box_surface((0.10, 0.05, 0.06), Rotation.from_euler("z", 0.3).as_matrix(), np.array([0.3, 0.0, 0.0]),
                         noise=0.001)
    rng = np.random.default_rng(5)
    stray = cloud[rng.choice(len(cloud), max(1, len(cloud) * 3 // 1000))] + [0, 0, 0.0]
    stray[:, 2] += rng.uniform(0.01, 0.25, len(stray))                 # 0.3 % of points floating above
    g = predict_grasp(np.vstack([cloud, stray]), "pca")
    assert g.adjustments == ()
    assert g.position_m[2] == pytest.approx(0.06 - 0.03, abs=0.003)
    assert to_rotation(g.quaternion_wxyz).as_matrix()[2, 2] == pytest.approx(-1.0)


def test_widths_and_the_narrowest_direction():
    cloud = _box_surface((0.14, 0.06, 0.05), Rotation.from_euler("z", 0.5).as_matrix(), np.array([0.3, 0, 0]))
    w, yaw = narrowest(cloud)
    assert w == pytest.approx(0.06, abs=0.003)
    assert abs(np.sin(yaw - (0.5 + np.pi / 2))) < np.sin(np.radians(3))
    assert width_across(cloud, [np.cos(0.5), np.sin(0.5), 0], [0, 0, -1]) == pytest.approx(0.14, abs=0.004)
    assert JawGeometry().max_width_m == pytest.approx(0.09)


def test_a_closing_axis_too_wide_for_the_jaws_turns_to_the_narrowest():
    cloud = _box_surface((0.14, 0.06, 0.05), np.eye(3), np.array([0.3, 0, 0]))
    along_long = top_down_quaternion(0.0)           # closing along base x: across 14 cm
    assert width_across(cloud, to_rotation(along_long).as_matrix()[:, 1], [0, 0, -1]) > 0.13
    g = finish_grasp(cloud, along_long, "test")
    # a 5 cm box: the finger tips (25 mm below the TCP) also keep off the table
    assert g.adjustments == ("narrowest", "tips_above_table")
    assert g.closing_width_m == pytest.approx(0.06, abs=0.004)
    kept = finish_grasp(cloud, top_down_quaternion(np.pi / 2), "test")   # already across the 6 cm side
    assert kept.adjustments == ("tips_above_table",) and kept.closing_width_m == pytest.approx(0.06, abs=0.004)


def _capture(spec, x=0.28, y=0.0, seed=3):
    cam = SyntheticCamera(Placement(spec, x, y, 0.4), overhead_view(0.275, 0.0, 0.475), seed=seed)
    return cam.capture()


def test_a_ball_too_wide_for_the_jaws_is_refused_with_its_reason():
    big = replace(get_object("ball"), name="big_ball", radius_m=0.07)
    f = _capture(big)
    p = perceive(f, f.truth.T_base_camera, {}, mask=f.truth.mask, grasp_model="pca")
    assert p.tool == "none" and p.grasp is None
    assert p.reason.startswith("cannot pick: ")
    assert "wide" in p.reason and "jaws open 10.0 cm" in p.reason and "no flat face fits the cup" in p.reason


def test_the_paper_ball_still_gets_a_jaw_grasp():
    f = _capture(get_object("ball"))
    p = perceive(f, f.truth.T_base_camera, {}, mask=f.truth.mask, grasp_model="pca")
    assert p.tool == "parallel" and p.grasp is not None
    assert p.grasp_info["closing_width_m"] == pytest.approx(0.068, abs=0.006)


def test_cli_predict_filters_the_cloud_and_plots_the_jaws(tmp_path, capsys):
    import json

    from gripsense.cli import main

    cloud = _box_surface((0.10, 0.05, 0.06), np.eye(3), np.array([0.3, 0.0, 0.0]), noise=0.001)
    ring = np.c_[np.random.default_rng(0).uniform(0.24, 0.36, 500), np.random.default_rng(1).uniform(-0.04, 0.04, 500),
                 np.zeros(500)]
    np.save(tmp_path / "c.npy", np.vstack([cloud, ring]))
    assert main(["grasp", "predict", "--cloud", str(tmp_path / "c.npy"), "--checkpoint", "pca", "--json",
                 "--plot", str(tmp_path / "g.png")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["closing_width_m"] == pytest.approx(0.05, abs=0.004)      # the ring did not widen it
    assert (tmp_path / "g.png").stat().st_size > 10_000
