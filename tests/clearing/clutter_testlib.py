"""Scenes made by hand for the clearing tests: catalogue objects at rest on the bare table."""

import mujoco
import numpy as np

from gripsense.camera.synthetic import Placement
from gripsense.clearing.scene import ClutterObject
from gripsense.objects import get_object


def resting(k, name, x, y, yaw=0.0, rest="upright"):
    """A catalogue object at rest on the bare table (the camera's Placement), as a scene object."""
    spec = get_object(name)
    T = Placement(spec, x, y, yaw, rest).T_base_object
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, T[:3, :3].reshape(9))
    return ClutterObject(k, spec, rest, tuple(T[:3, 3]), tuple(q))
