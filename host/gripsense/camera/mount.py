"""Where the D435i sits on the Lite 6 flange (eye-in-hand), and the camera pose from an arm pose.

DEFAULT_T_FLANGE_CAMERA is a plausible printed bracket, not a measurement: the D435i clamped
to the side of the flange with its optical axis parallel to the tool axis (flange z), the
colour camera's optical centre 70 mm off the flange axis along flange -x and 35 mm behind
the flange face (so the tool sticks out in front of the lens and stays out of most of the
image). The camera's x axis is the flange's y axis, so that with the tool pointing down the
image looks at the table square-on. The hand-eye calibration
(`gripsense.calibration`) measures the real transform on the bench and replaces this one.
"""

from __future__ import annotations

import numpy as np

from gripsense.errors import InputError

DEFAULT_T_FLANGE_CAMERA = np.array([
    [0.0, -1.0, 0.0, -0.070],
    [1.0, 0.0, 0.0, 0.000],
    [0.0, 0.0, 1.0, -0.035],
    [0.0, 0.0, 0.0, 1.0],
])


def camera_pose(T_base_flange: np.ndarray, T_flange_camera: np.ndarray | None = None) -> np.ndarray:
    """T_base_camera = T_base_flange @ T_flange_camera (the default mount unless one is given)."""
    Tbf = np.asarray(T_base_flange, dtype=float)
    Tfc = DEFAULT_T_FLANGE_CAMERA if T_flange_camera is None else np.asarray(T_flange_camera, dtype=float)
    for name, T in (("T_base_flange", Tbf), ("T_flange_camera", Tfc)):
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InputError(f"{name} has shape {T.shape} or non-finite values: expected a finite 4x4 transform")
    return Tbf @ Tfc
