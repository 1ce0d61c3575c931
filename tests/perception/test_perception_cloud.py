"""Point clouds: deprojection against the pinhole model, base-frame transform, voxels, file formats."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from gripsense.camera import Intrinsics
from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view
from gripsense.errors import InputError
from gripsense.objects import get_object
from gripsense.perception.pointcloud import (deproject, load_cloud, object_cloud, save_cloud, transform_points,
                                             voxel_downsample)

SMALL = Intrinsics(160, 120, 154.0, 150.0, 79.5, 59.5)


@given(u=st.integers(0, 159), v=st.integers(0, 119), z=st.floats(0.1, 5.0))
def test_deprojected_point_projects_back_to_its_pixel(u, v, z):
    depth = np.zeros((120, 160), np.float32)
    depth[v, u] = z
    (p,) = deproject(depth, None, SMALL)
    assert p[2] == pytest.approx(z, rel=1e-6)
    assert SMALL.fx * p[0] / p[2] + SMALL.cx == pytest.approx(u, abs=1e-4)
    assert SMALL.fy * p[1] / p[2] + SMALL.cy == pytest.approx(v, abs=1e-4)


def test_mask_and_invalid_depth_are_excluded():
    depth = np.full((120, 160), 0.5, np.float32)
    depth[0, :10] = 0
    depth[1, :10] = np.nan
    mask = np.zeros((120, 160), bool)
    mask[:3, :10] = True
    assert len(deproject(depth, mask, SMALL)) == 10
    assert len(deproject(depth, None, SMALL)) == 120 * 160 - 20
    with pytest.raises(InputError, match="mask has shape"):
        deproject(depth, mask[:10], SMALL)
    with pytest.raises(InputError, match="depth has shape"):
        deproject(depth[:10], None, SMALL)


def test_object_cloud_lands_on_the_box_in_the_base_frame():
    box = get_object("box")
    cam = SyntheticCamera(Placement(box, 0.28, 0.05, 0.4), overhead_view(0.28, 0.05, 0.4, tilt_rad=0.3), seed=0,
                          intrinsics=SMALL, noise=False)
    f = cam.capture()
    pts = object_cloud(f, f.truth.mask, f.truth.T_base_camera)
    local = transform_points(np.linalg.inv(f.truth.T_base_object), pts)
    half = np.array(box.size_m) / 2
    assert np.all(np.abs(local[:, 0]) <= half[0] + 1e-6) and np.all(np.abs(local[:, 1]) <= half[1] + 1e-6)
    assert np.all((local[:, 2] >= -1e-6) & (local[:, 2] <= box.size_m[2] + 1e-6))
    assert np.isclose(local[:, 2].max(), box.size_m[2], atol=1e-6)


def test_transform_points_matches_homogeneous_multiplication():
    rng = np.random.default_rng(0)
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=1).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.3]
    p = rng.normal(size=(50, 3))
    expected = (T @ np.c_[p, np.ones(50)].T).T[:, :3]
    assert np.allclose(transform_points(T, p), expected)
    with pytest.raises(InputError):
        transform_points(T, p[:, :2])


def test_voxel_downsample_keeps_one_mean_point_per_voxel():
    pts = np.array([[0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.011, 0.0, 0.0]])
    out = voxel_downsample(pts, 0.01)
    assert len(out) == 2
    assert np.allclose(sorted(out[:, 0]), [0.002, 0.011])
    with pytest.raises(InputError):
        voxel_downsample(pts, 0)


@pytest.mark.parametrize("suffix", [".npy", ".ply"])
def test_cloud_files_round_trip(tmp_path, suffix):
    pts = np.random.default_rng(1).normal(size=(100, 3))
    path = save_cloud(pts, tmp_path / f"c{suffix}")
    assert np.allclose(load_cloud(path), pts, atol=1e-6)


def test_binary_ply_with_extra_properties_reads(tmp_path):
    pts = np.random.default_rng(2).normal(size=(20, 3)).astype(np.float32)
    rec = np.zeros(20, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    rec["x"], rec["y"], rec["z"] = pts.T
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex 20\nproperty float x\nproperty float y\n"
              "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    path = tmp_path / "b.ply"
    path.write_bytes(header.encode() + rec.tobytes())
    assert np.allclose(load_cloud(path), pts)


def test_unusable_cloud_files_give_clear_errors(tmp_path):
    np.save(tmp_path / "flat.npy", np.zeros((10, 2)))
    with pytest.raises(InputError, match="expected N x 3"):
        load_cloud(tmp_path / "flat.npy")
    (tmp_path / "junk.ply").write_text("hello")
    with pytest.raises(InputError, match="unreadable"):
        load_cloud(tmp_path / "junk.ply")
    with pytest.raises(InputError, match="suffix"):
        load_cloud(tmp_path.joinpath("x.txt").write_text("1") and tmp_path / "x.txt")
    with pytest.raises(InputError, match="does not exist"):
        load_cloud(tmp_path / "nope.npy")
