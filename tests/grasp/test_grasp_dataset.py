"""Dataset format, bad files, augmentation, normalisation, splits, real-capture annotation."""

import numpy as np
import pytest

from gripsense.camera.synthetic import Placement
from gripsense.errors import InputError
from gripsense.grasp.annotate import annotate
from gripsense.grasp.dataset import AUGMENT_ANGLES_DEG, GraspDataset, check_cloud, normalise, resample
from gripsense.grasp.real import annotated_sample, tcp_pose_to_si
from gripsense.grasp.rotations import geodesic_deg, to_rotation
from gripsense.objects import get_object

from grasp_testdata import box_dataset


def test_save_load_round_trip(tmp_path):
    data = box_dataset(4, 32)
    path = data.save(tmp_path / "d.npz")
    back = GraspDataset.load(path)
    for name in ("points", "quaternion", "position", "object_name", "yaw_order", "capture", "rotation_deg"):
        assert np.array_equal(getattr(back, name), getattr(data, name))
    assert back.meta["seed"] == 0


def test_bad_dataset_files_get_one_clear_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        GraspDataset.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a gripsense grasp dataset"):
        GraspDataset.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", points=np.zeros((1, 4, 3)))
    with pytest.raises(InputError, match="not a gripsense grasp dataset"):
        GraspDataset.load(tmp_path / "other.npz")


def test_augmentation_is_the_papers_and_agrees_with_annotating_the_turned_object():
    assert len(AUGMENT_ANGLES_DEG) == 15 and AUGMENT_ANGLES_DEG[0] == -35 and AUGMENT_ANGLES_DEG[-1] == 35
    box = get_object("box")
    placement = Placement(box, 0.3, 0.05, 0.7)
    label = annotate(placement)
    points = np.random.default_rng(0).normal(size=(64, 3)) * 0.02 + [0.3, 0.05, 0.03]
    data = GraspDataset(points[None], label.quaternion_wxyz[None], label.position_m[None], np.array(["box"]),
                        np.array([2]), np.array([0]), np.zeros(1))
    augmented = data.augment()
    assert len(augmented) == 15
    for i, angle in enumerate(AUGMENT_ANGLES_DEG):
        t = np.radians(angle)
        c, s = np.cos(t), np.sin(t)
        turned = Placement(box, c * 0.3 - s * 0.05, s * 0.3 + c * 0.05, 0.7 + t)
        expected = annotate(turned)
        assert geodesic_deg(augmented.quaternion[i], expected.quaternion_wxyz) < 1e-4
        assert np.allclose(augmented.position[i], expected.position_m)
        assert np.allclose(augmented.points[i], points @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T, atol=1e-6)


def test_normalise_puts_clouds_in_the_unit_ball_and_keeps_orientation():
    points = np.random.default_rng(1).normal(size=(3, 100, 3)) * 0.05 + 0.3
    out, centre, scale = normalise(points)
    assert out.shape == points.shape and np.abs(out).max() <= 1.0 + 1e-6
    assert np.allclose(np.linalg.norm(out, axis=-1).max(-1), 1.0, atol=1e-6)
    assert np.allclose(out * scale[:, None, None] + centre[:, None, :], points, atol=1e-6)


def test_split_keeps_captures_together_and_is_seeded():
    data = box_dataset(10, 16).augment((-5, 0, 5))
    train, test = data.split(0.3, seed=4)
    assert not set(train.capture) & set(test.capture)
    assert len(train) + len(test) == len(data) and len(test) == 9
    again, _ = data.split(0.3, seed=4)
    assert np.array_equal(again.capture, train.capture)
    with pytest.raises(InputError, match="test fraction"):
        data.split(1.5, 0)


def test_dataset_a_and_b_targets():
    data = box_dataset(30, 8)
    b = data.targets("B", 0)
    a = data.targets("A", 0)
    assert np.all(b[:, 0] >= 0)
    assert np.allclose(np.abs(a), np.abs(b)) and (np.sign(a) != np.sign(b)).any()
    with pytest.raises(InputError, match="A or B"):
        data.targets("C", 0)


def test_check_cloud_names_the_problem():
    good = np.random.default_rng(0).normal(size=(50, 3))
    assert check_cloud(good).shape == (50, 3)
    bad = good.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InputError, match="NaN"):
        check_cloud(bad)
    with pytest.raises(InputError, match="only 5 points"):
        check_cloud(good[:5])
    with pytest.raises(InputError, match=r"shape \(N, 3\)"):
        check_cloud(good[:, :2])
    with pytest.raises(InputError, match="coincide"):
        check_cloud(np.ones((40, 3)))
    assert resample(good, 80, np.random.default_rng(0)).shape == (80, 3)
    assert len(np.unique(resample(good, 20, np.random.default_rng(0)), axis=0)) == 20


def test_real_capture_annotation_converts_xarm_units():
    position, q = tcp_pose_to_si([300.0, -20.0, 150.0, 180.0, 0.0, 30.0])
    assert np.allclose(position, [0.3, -0.02, 0.15])
    m = to_rotation(q).as_matrix()
    assert np.allclose(m[:, 2], [0, 0, -1], atol=1e-9)     # roll 180°: TCP z points down
    cloud = np.random.default_rng(0).normal(size=(500, 3)) * 0.02 + [0.3, -0.02, 0.03]
    sample = annotated_sample(cloud, [300.0, -20.0, 150.0, 180.0, 0.0, 30.0], "mug", 256, 0)
    assert sample.points.shape == (1, 256, 3) and sample.object_name[0] == "mug"
    assert geodesic_deg(sample.quaternion[0], q) < 1e-4 or geodesic_deg(sample.quaternion[0], q) > 179.9
    with pytest.raises(InputError, match="TCP pose"):
        tcp_pose_to_si([1, 2, 3])
