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
from gripsense.pipeline.grip_limits import looks_like_open_container, max_grip_force_mn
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


def test_degenerate_clouds_are_not_containers():
    assert not looks_like_open_container(np.zeros((10, 3)))
    flat = np.c_[np.random.default_rng(0).uniform(0, 0.05, (500, 2)), np.zeros(500)]
    assert not looks_like_open_container(flat)
