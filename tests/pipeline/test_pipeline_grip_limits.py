"""The open-container test that lowers the grip force limit for cups, on synthetic renders."""

import numpy as np
import pytest

from gripsense.arm.sim import SimulatedLite6
from gripsense.camera.mount import camera_pose
from gripsense.camera.synthetic import Placement, SyntheticCamera
from gripsense.config.cell import load_cell
from gripsense.perception.cloud_filter import clean_object_cloud
from gripsense.perception.pointcloud import object_cloud, voxel_downsample
from gripsense.perception.segment import segment
from gripsense.perception.containers import looks_like_open_container
from gripsense.pipeline.grip_limits import max_grip_force_mn
from gripsense.pipeline.scenario import draw_scenario

CELL = load_cell()


def observed_cloud(name: str, seed: int) -> np.ndarray:
    arm = SimulatedLite6.from_cell(CELL)
    arm.connect()
    T = camera_pose(arm.get_flange_pose().as_matrix())
    sc = draw_scenario(name, seed, (CELL.pick_area.x_m, CELL.pick_area.y_m))
    frame = SyntheticCamera(Placement(sc.spec, sc.x_m, sc.y_m, sc.yaw_rad), T, seed).capture()
    # What the pick hands the test: perceive's cleaned cloud.
    return clean_object_cloud(voxel_downsample(object_cloud(frame, segment(frame), T), 0.002)).points


@pytest.mark.parametrize("name, expected", [("paper_cup", True), ("ball", False), ("bottle", False),
                                            ("box", False), ("wooden_block", False)])
@pytest.mark.parametrize("seed", [0, 3])
def test_only_the_cup_looks_like_an_open_container(name, expected, seed):
    assert looks_like_open_container(observed_cloud(name, seed)) is expected


def test_the_cup_gets_the_lower_limit():
    limit, open_container = max_grip_force_mn(observed_cloud("paper_cup", 1), CELL.gripper)
    assert open_container and limit == round(CELL.gripper.open_container_max_force_n * 1000)
    assert max_grip_force_mn(observed_cloud("bottle", 1), CELL.gripper)[0] == round(CELL.gripper.max_grip_force_n * 1000)


@pytest.mark.parametrize("name, expected", [("paper_cup", True), ("bottle", False), ("ball", False)])
@pytest.mark.parametrize("seed", [4, 7, 9])
def test_a_few_stray_points_make_no_container_and_hide_none(name, expected, seed):
    # 0.3 % of the cloud drawn anywhere in its box, up to 1 cm over it (flying pixels the filter
    # missed): before the rim's points had to be dense, one at the rim's height made a bottle "open"
    cloud = observed_cloud(name, 1)
    rng = np.random.default_rng(seed)
    lo, hi = cloud.min(axis=0) - [0.03, 0.03, 0.0], cloud.max(axis=0) + [0.03, 0.03, 0.01]
    stray = rng.uniform(lo, hi, size=(max(1, round(0.003 * len(cloud))), 3))
    assert looks_like_open_container(np.vstack([cloud, stray])) is expected


def test_degenerate_clouds_are_not_containers():
    assert not looks_like_open_container(np.zeros((10, 3)))
    flat = np.c_[np.random.default_rng(0).uniform(0, 0.05, (500, 2)), np.zeros(500)]
    assert not looks_like_open_container(flat)


def _observed(spec, rest: str, yaw: float, seed: int) -> np.ndarray:
    arm = SimulatedLite6.from_cell(CELL)
    arm.connect()
    T = camera_pose(arm.get_flange_pose().as_matrix())
    x, y = float(np.mean(CELL.pick_area.x_m)), float(np.mean(CELL.pick_area.y_m))
    frame = SyntheticCamera(Placement(spec, x, y, yaw, rest), T, seed).capture()
    return clean_object_cloud(voxel_downsample(object_cloud(frame, segment(frame), T), 0.002)).points


# draws the rule was not tuned on (it was on the catalogue's and family seeds 0-3)
LYING = [("cup", s, True) for s in (11, 12, 13, 14)] + [("bottle", s, False) for s in (11, 12, 13)] + \
        [("can", 11, False), ("cylinder", 12, False), ("box", 13, False), ("pen", 14, False)]


@pytest.mark.parametrize("family, draw, expected", LYING)
@pytest.mark.parametrize("yaw", [0.4, 2.0])
def test_a_cup_lying_on_its_side_gets_the_lower_limit_and_other_lying_objects_do_not(family, draw, expected, yaw):
    """Lying, a paper cup shows no inside from above; its outline tapers as a cone's, a bottle's
    steps down at the shoulder, a can's, box's or pen's is flat."""
    from gripsense.family import draw_object
    from gripsense.perception.containers import looks_like_lying_cup
    cloud = _observed(draw_object(family, draw), "lying" if family != "box" else "upright", yaw, draw)
    assert looks_like_lying_cup(cloud) is expected
    limit, open_container = max_grip_force_mn(cloud, CELL.gripper)
    assert open_container is expected
    assert limit == round((CELL.gripper.open_container_max_force_n if expected else CELL.gripper.max_grip_force_n) * 1000)


@pytest.mark.parametrize("name, rest", [("paper_cup", "lying"), ("paper_cup", "upright"), ("bottle", "upright"),
                                        ("ball", "upright"), ("wooden_block", "upright")])
def test_only_the_catalogue_cup_lying_tapers(name, rest):
    from gripsense.objects import get_object
    from gripsense.perception.containers import looks_like_lying_cup
    assert looks_like_lying_cup(_observed(get_object(name), rest, 1.1, 7)) is (rest == "lying")
