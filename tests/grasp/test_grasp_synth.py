"""Synthetic grasp data from the perception team's camera: labels, clouds, position rule, PCA."""

import numpy as np
import pytest

from gripsense.errors import InputError
from gripsense.grasp.evaluate import evaluate_model
from gripsense.grasp.position import grasp_position
from gripsense.grasp.synth import synthesize
from gripsense.objects import OBJECTS


@pytest.fixture(scope="module")
def data():
    return synthesize(10, seed=3, num_points=128)


def test_every_object_takes_its_turn_and_clouds_sit_under_their_grasps(data):
    assert len(data) == 10 and data.points.shape == (10, 128, 3)
    assert list(data.object_name[:5]) == list(OBJECTS)
    for cloud, position, name in zip(data.points, data.position, data.object_name):
        spec = OBJECTS[name]
        reach = max(spec.radius_m, *spec.size_m[:2]) + 0.01
        assert np.linalg.norm(cloud[:, :2].mean(0) - position[:2]) < reach
        assert 0.0 < position[2] < cloud[:, 2].max() + 1e-3


def test_synthesis_is_seeded(data):
    again = synthesize(2, seed=3, num_points=128)
    assert np.array_equal(again.points, data.points[:2])
    assert np.array_equal(again.quaternion, data.quaternion[:2])


def test_position_rule_recovers_the_annotated_position(data):
    errors = [np.linalg.norm(grasp_position(c, q) - p) for c, q, p in zip(data.points, data.quaternion, data.position)]
    assert np.median(errors) < 0.01


def test_pca_baseline_finds_the_box_yaw_up_to_symmetry(data):
    boxes = data.subset(np.flatnonzero(data.object_name == "box"))
    assert evaluate_model(None, boxes).symmetric_mean_deg < 15.0


def test_bad_requests_are_refused():
    with pytest.raises(InputError, match="captures"):
        synthesize(0, seed=1)
    with pytest.raises(InputError, match="unknown object"):
        synthesize(1, seed=1, objects=["teapot"])
