"""Changing the tool rebuilds the MuJoCo scene with the objects where they are (issue 12): a body
that settled before the grasp is gripped where it settled, and the judge keeps what it saw."""

import mujoco
import numpy as np

from gripsense.camera.synthetic import Placement
from gripsense.objects import get_object
from gripsense.world.world import World


def test_the_cup_world_takes_the_objects_where_the_jaw_world_left_them():
    box = Placement(get_object("box"), 0.28, 0.0, 0.3)
    jaws = World(box, tool="parallel", seed=1)
    j = mujoco.mj_name2id(jaws.model, mujoco.mjtObj.mjOBJ_JOINT, "obj0_free")
    qa = int(jaws.model.jnt_qposadr[j])
    jaws.data.qpos[qa:qa + 2] += [0.004, -0.003]          # pushed 5 mm across the table
    mujoco.mj_forward(jaws.model, jaws.data)
    for _ in range(50):
        jaws.step(None)
    cup = World(box, tool="vacuum", seed=1)
    before = cup.object_pose()
    cup.carry_over_objects(jaws)
    np.testing.assert_allclose(cup.object_pose(), jaws.object_pose(), atol=1e-6)   # xpos lags qpos by a step
    assert np.linalg.norm(cup.object_pose()[:2, 3] - before[:2, 3]) > 0.004
    # the judge still measures from where the scenario put it: the push is seen
    for _ in range(20):
        cup.step(None)
    v = cup.judge()
    assert v.pushed and v.pushed_m > 0.004
