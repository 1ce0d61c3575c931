"""Scenes made by hand for the clearing tests: catalogue objects at rest on the bare table."""

from pathlib import Path

import mujoco
import numpy as np

from gripsense.camera.synthetic import Placement
from gripsense.clearing.scene import ClutterObject, clearing_cell_path
from gripsense.objects import get_object


def resting(k, name, x, y, yaw=0.0, rest="upright", spec=None):
    """A catalogue object (or `spec`, e.g. one with its own mass) at rest on the bare table (the
    camera's Placement), as a scene object."""
    spec = spec or get_object(name)
    T = Placement(spec, x, y, yaw, rest).T_base_object
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, T[:3, :3].reshape(9))
    return ClutterObject(k, spec, rest, tuple(T[:3, 3]), tuple(q))


def clearing_cell_with_holdoff(tmp_path, holdoff_s: float, first_grip_n: float = 3.0) -> Path:
    """The packaged clearing cell with `[gripper] compensation_holdoff_s` set to `holdoff_s` (and
    `first_grip_threshold_n` to `first_grip_n`), written under tmp_path."""
    text = Path(clearing_cell_path()).read_text()
    assert "compensation_holdoff_s = 0.3" in text and "first_grip_threshold_n = 3.0" in text
    path = tmp_path / "cell.toml"
    path.write_text(text.replace("compensation_holdoff_s = 0.3", f"compensation_holdoff_s = {holdoff_s}")
                    .replace("first_grip_threshold_n = 3.0", f"first_grip_threshold_n = {first_grip_n}"))
    return path
