"""What a D435i does to true depth, as one seeded model with named conditions (the synthetic cameras' sensor).

`apply_sensor(depth_m, incidence_cos, rng, model)` turns a noise-free depth image (metres along
the optical axis, 0 = nothing) into what the camera would report. `SensorModel()` is the nominal
D435i at 640x480; `SensorModel.with_rms_at(0.002)` scales the stereo noise so that its RMS is
2 mm at the working distance. Every number and its source is in the field comments.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

# D435i stereo geometry (Intel's depth RMS formula: sigma_z = z^2 * subpixel / (focal * baseline)).
BASELINE_M = 0.050              # D435i datasheet: 50 mm stereo baseline
DEPTH_FOCAL_PX = 383.0          # left imager focal length at 640x480 (factory calibration, typical)
WORKING_DISTANCE_M = 0.45       # the eye-in-hand camera's distance to the table from the initial pose


@dataclass(frozen=True)
class SensorModel:
    """The error model of one depth camera condition (SI units, probabilities per pixel)."""

    subpixel_rms_px: float = 0.08   # Intel D400 tuning guide: 0.05-0.1 px subpixel RMS on textured scenes
    focal_px: float = DEPTH_FOCAL_PX
    baseline_m: float = BASELINE_M
    quantisation_m: float = 0.001   # the D435i's default depth unit
    edge_jump_m: float = 0.015      # a depth step larger than this between neighbours is a depth edge
    edge_hole_p: float = 0.7        # share of edge pixels the matcher leaves empty
    shadow: bool = True             # the stereo shadow beside near objects
    dropout_p: float = 0.002        # random invalid pixels
    min_depth_m: float = 0.17       # D435i minimum depth at 640x480
    max_depth_m: float = 6.0

    def rms_at(self, z_m) -> np.ndarray:
        """Stereo depth RMS (m) at distance z (m), for surfaces facing the camera."""
        z = np.asarray(z_m, dtype=float)
        return z * z * self.subpixel_rms_px / (self.focal_px * self.baseline_m)

    def with_rms_at(self, rms_m: float, z_m: float = WORKING_DISTANCE_M) -> "SensorModel":
        """The same model with its subpixel error scaled so that the RMS at `z_m` is `rms_m`."""
        return replace(self, subpixel_rms_px=rms_m * self.focal_px * self.baseline_m / (z_m * z_m))


def apply_sensor(depth_m: np.ndarray, incidence_cos: np.ndarray, rng: np.random.Generator,
                 model: SensorModel = SensorModel()) -> np.ndarray:
    """(H,W) float32 depth as the camera reports it (0 = no depth) for true depth `depth_m`.

    `incidence_cos` is |cos| of the angle between each pixel's ray and the surface normal.
    """
    z = depth_m.astype(np.float64)
    valid = z > 0
    # Noise grows with z^2 and at grazing incidence (the stereo match smears across the slope).
    sigma = model.rms_at(z) / np.sqrt(np.clip(incidence_cos, 0.15, 1.0))
    noisy = z + rng.normal(0.0, 1.0, z.shape) * sigma
    noisy = np.round(noisy / model.quantisation_m) * model.quantisation_m

    covered = np.full(z.shape, False)
    if model.shadow:
        # Stereo shadow: a background pixel the right imager (baseline along +x) cannot see,
        # because a nearer surface to its right covers its position in the right image.
        with np.errstate(divide="ignore"):
            u_right = np.arange(z.shape[1])[None, :] - np.where(valid, model.focal_px * model.baseline_m / z, 0.0)
        u_right = np.where(valid, u_right, np.inf)
        suffix_min = np.minimum.accumulate(u_right[:, ::-1], axis=1)[:, ::-1]
        covered[:, :-1] = u_right[:, :-1] > suffix_min[:, 1:] + 0.5
    # Depth edges: the matcher fails where depth jumps by more than a couple of centimetres.
    pad = np.pad(np.where(valid, z, 0.0), 1, mode="edge")
    jumps = np.zeros(z.shape, dtype=bool)
    for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        nb = pad[1 + dy:1 + dy + z.shape[0], 1 + dx:1 + dx + z.shape[1]]
        jumps |= np.abs(nb - z) > model.edge_jump_m
    edge_holes = jumps & (rng.random(z.shape) < model.edge_hole_p)
    dropouts = rng.random(z.shape) < model.dropout_p
    out_of_range = (noisy < model.min_depth_m) | (noisy > model.max_depth_m)
    noisy[~valid | covered | edge_holes | dropouts | out_of_range] = 0.0
    return noisy.astype(np.float32)
