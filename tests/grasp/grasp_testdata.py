"""Small grasp datasets for tests: seeded point boxes whose grasp follows from their yaw.

Not a renderer: points fill a box uniformly, which is all a unit test of the learning code needs.
"""

import numpy as np

from gripsense.grasp.annotate import canonical_grasp, top_down_quaternion
from gripsense.grasp.dataset import GraspDataset


def box_dataset(captures: int = 8, points: int = 128, seed: int = 0, size=(0.12, 0.05, 0.06)) -> GraspDataset:
    rng = np.random.default_rng(seed)
    clouds, quats, positions = [], [], []
    for _ in range(captures):
        yaw = rng.uniform(-np.pi, np.pi)
        centre = np.array([rng.uniform(0.2, 0.35), rng.uniform(-0.1, 0.1), 0.0])
        local = rng.uniform(-0.5, 0.5, size=(points, 3)) * np.array(size) + np.array([0, 0, size[2] / 2])
        c, s = np.cos(yaw), np.sin(yaw)
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        clouds.append(local @ rz.T + centre)
        # Narrow side along local y: the jaws close along it.
        quats.append(canonical_grasp(top_down_quaternion(yaw + np.pi / 2), 2))
        positions.append(centre + np.array([0, 0, size[2] - 0.025]))
    m = captures
    return GraspDataset(np.array(clouds, dtype=np.float32), np.array(quats), np.array(positions),
                        np.array(["box"] * m), np.full(m, 2), np.arange(m), np.zeros(m),
                        meta={"generator": "tests box_dataset", "seed": seed})
