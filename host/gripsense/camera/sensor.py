"""What a D435i does to true depth, as one seeded model with named conditions (the synthetic cameras' sensor).

`apply_sensor(depth_m, incidence_cos, rng, model)` turns a noise-free depth image (metres along
the optical axis, 0 = nothing) into what the camera would report. `SensorModel()` is the nominal
D435i at 640x480; `SensorModel.with_rms_at(0.002)` scales the stereo noise so that its RMS is
2 mm at the working distance. `SENSOR_CONDITIONS` names the conditions the tests and the
evaluation use. Every number and its source is in the field comments.

The model, in the order it is applied (the image is the left imager's, which the D435i's depth
is referenced to; the right imager and the IR projector sit at +x, the image's right):

1. stereo noise, Gaussian, sigma = z^2 * subpixel / (focal * baseline), grown by
   1/sqrt(cos incidence) on slopes; then the 1 mm depth unit.
2. stereo shadow: a background pixel the right imager cannot see (a nearer surface to its right
   covers it) has no depth.
3. depth edges (a neighbour more than `edge_jump_m` away): a share become holes; of the rest, a
   share are flying (mixed) pixels reporting a depth between the near and the far surface.
4. IR-projector shadow: a background pixel the projector cannot light (a nearer surface covers
   it as seen from the projector) lost the projected texture; a share become holes. With the
   projector between the imagers this shadow lies on the same side as the stereo shadow, and
   mostly inside it; it adds holes beside thin and tall objects.
5. stray points: a small share of all pixels report a wrong depth between the minimum depth and
   the true surface (a false stereo match on speckle or a multipath reflection); in a point
   cloud they float above the object.
6. random drop-outs, and nothing nearer than the minimum depth or beyond the maximum.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from gripsense.errors import InputError

# D435i stereo geometry (Intel's depth RMS formula: sigma_z = z^2 * subpixel / (focal * baseline)).
BASELINE_M = 0.050              # D435i datasheet: 50 mm stereo baseline
DEPTH_FOCAL_PX = 383.0          # left imager focal length at 640x480 (factory calibration, typical)
WORKING_DISTANCE_M = 0.45       # the eye-in-hand camera's distance to the table from the initial pose


@dataclass(frozen=True)
class SensorModel:
    """The error model of one depth camera condition (SI units, probabilities per pixel).

    `SensorModel()` is the nominal D435i at 640x480 with the default preset, flying pixels and
    stray points included. `SENSOR_CONDITIONS` holds the named variants.
    """

    subpixel_rms_px: float = 0.08   # Intel, "Tuning depth cameras for best performance": ~0.08 px subpixel RMS on textured scenes (0.05-0.1)
    focal_px: float = DEPTH_FOCAL_PX
    baseline_m: float = BASELINE_M
    grazing_cos_floor: float = 0.15  # assumption: noise grows as 1/sqrt(cos) down to 81 deg incidence, then stays
    quantisation_m: float = 0.001   # the D435i's default depth unit (1 mm)
    edge_jump_m: float = 0.015      # assumption: a step larger than this between 4-neighbours is a depth edge
    edge_hole_p: float = 0.6        # assumption: share of edge pixels the matcher leaves empty (the rest match, some wrongly)
    flying_pixel_p: float = 0.5     # assumption: share of the non-hole edge pixels that mix the two surfaces (flying pixels)
    shadow: bool = True             # the stereo shadow left of near objects (D400 datasheet: depth is referenced to the left imager)
    shadow_focal_px: float | None = None  # focal length (px) of the image the shadows are drawn in; None: the image's own
    shadow_method: str = "zbuffer"  # "zbuffer": what the offset viewpoint really sees; "ordering": the rule before issue 11
    projector_offset_m: float = 0.025  # assumption: between the imagers as on the D435's front (placement: Intel, "Projectors for D400", Fig. 1); 25 mm, midway
    projector_shadow_hole_p: float = 0.5  # assumption: share of unlit background pixels that fail (the table's own texture saves the rest)
    stray_p: float = 0.002          # assumption: 0.2 % of pixels with a false match in front of the surface (0.1-0.3 % seen in the clouds)
    dropout_p: float = 0.002        # assumption: random invalid pixels
    min_depth_m: float = 0.17       # assumption: the D435i's minimum depth at 640x480 (Intel's tuning guide: MinZ shrinks with the resolution)
    max_depth_m: float = 6.0        # assumption: beyond the working range; never reached on a table

    def __post_init__(self):
        for name in ("edge_hole_p", "flying_pixel_p", "projector_shadow_hole_p", "stray_p", "dropout_p"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise InputError(f"SensorModel.{name} = {p} is not a probability: give a value in [0, 1]")
        if self.subpixel_rms_px < 0 or self.quantisation_m < 0:
            raise InputError("SensorModel noise and quantisation must not be negative: give values >= 0")
        if self.shadow_method not in ("zbuffer", "ordering"):
            raise InputError(f"SensorModel.shadow_method = {self.shadow_method!r}: use 'zbuffer' or 'ordering'")
        if not 0 <= self.min_depth_m < self.max_depth_m:
            raise InputError(f"SensorModel depth range [{self.min_depth_m}, {self.max_depth_m}] m is empty: "
                             "give 0 <= min_depth_m < max_depth_m")

    def rms_at(self, z_m) -> np.ndarray:
        """Stereo depth RMS (m) at distance z (m), for surfaces facing the camera."""
        z = np.asarray(z_m, dtype=float)
        return z * z * self.subpixel_rms_px / (self.focal_px * self.baseline_m)

    def with_rms_at(self, rms_m: float, z_m: float = WORKING_DISTANCE_M) -> "SensorModel":
        """The same model with its subpixel error scaled so that the RMS at `z_m` is `rms_m`."""
        if rms_m < 0 or z_m <= 0:
            raise InputError(f"with_rms_at({rms_m}, {z_m}): give rms_m >= 0 and z_m > 0 (metres)")
        return replace(self, subpixel_rms_px=rms_m * self.focal_px * self.baseline_m / (z_m * z_m))


# No error at all: the true depth, every pixel (depth 0 only where nothing was hit).
IDEAL = SensorModel(subpixel_rms_px=0.0, quantisation_m=0.0, edge_hole_p=0.0, flying_pixel_p=0.0, shadow=False,
                    projector_shadow_hole_p=0.0, stray_p=0.0, dropout_p=0.0, min_depth_m=0.0, max_depth_m=np.inf)

# The model before issue 11, exactly (same numbers, same random draws): no flying pixels, no
# projector shadow, no stray points, 70 % edge holes, the shadow by the ordering rule and drawn
# with the depth imager's focal length in the colour image.
LEGACY = SensorModel(edge_hole_p=0.7, flying_pixel_p=0.0, shadow_focal_px=DEPTH_FOCAL_PX, shadow_method="ordering",
                     projector_shadow_hole_p=0.0, stray_p=0.0)

SENSOR_CONDITIONS: dict[str, SensorModel] = {
    "ideal": IDEAL,
    "d435i": SensorModel(),
    "rms1mm": SensorModel().with_rms_at(0.001),
    "rms2mm": SensorModel().with_rms_at(0.002),
    "legacy": LEGACY,
}


def _occluded(z: np.ndarray, valid: np.ndarray, focal_px: float, offset_m: float, jump_m: float,
              method: str = "zbuffer") -> np.ndarray:
    """Pixels a viewpoint `offset_m` to the right (+x) of the camera cannot see: a nearer surface covers them.

    A pixel u at depth z lands at u - f*b/z as seen from the offset viewpoint. "zbuffer": each
    row's surfaces (runs of neighbours less than `jump_m` apart) are drawn at their landing
    positions in half-pixel bins, nearest kept, and a pixel is covered where a surface more
    than `jump_m` nearer lands on it. "ordering" (the model before issue 11): covered when any pixel to its right
    lands further left, which is right beside wide objects and too wide beside thin ones.
    Landing outside the image is not counted (the D435i's invalid band at the left edge of its
    depth image falls outside the narrower colour view the depth is aligned to).
    """
    covered = np.full(z.shape, False)
    if offset_m <= 0:
        return covered
    H, W = z.shape
    x = np.arange(W)[None, :] - focal_px * offset_m / np.where(valid, z, 1.0)
    if method == "ordering":
        x = np.where(valid, x, np.inf)
        suffix_min = np.minimum.accumulate(x[:, ::-1], axis=1)[:, ::-1]
        covered[:, :-1] = x[:, :-1] > suffix_min[:, 1:] + 0.5
        return covered
    # Each pixel (its own width) and each continuous pair of neighbours (the slope between their
    # landings) covers the half-pixel bins whose centres lie under it; a pixel is covered where
    # a nearer surface covers the bin it lands in.
    sub = 2
    X = x * sub
    zz = np.where(valid, z, np.inf)
    # Only a surface more than jump_m nearer than the farthest point of its row can cover
    # anything, and only a point more than jump_m beyond the nearest can be covered.
    row_far = np.where(valid, z, -np.inf).max(axis=1, keepdims=True)
    row_near = zz.min(axis=1, keepdims=True)
    occluder = valid & (z < row_far - jump_m)
    pair = (occluder[:, :-1] | occluder[:, 1:]) & valid[:, :-1] & valid[:, 1:] & (np.abs(z[:, 1:] - z[:, :-1]) < jump_m)
    rows = np.broadcast_to(np.arange(H)[:, None] * (W * sub), z.shape)
    b0 = np.ceil(np.concatenate([X[occluder] - sub / 2, np.minimum(X[:, :-1], X[:, 1:])[pair]])).astype(np.int64)
    b1 = np.floor(np.concatenate([X[occluder] + sub / 2, np.maximum(X[:, :-1], X[:, 1:])[pair]])).astype(np.int64)
    depth = np.concatenate([z[occluder], np.minimum(z[:, :-1], z[:, 1:])[pair]])
    base = np.concatenate([rows[occluder], rows[:, :-1][pair]])
    keep = b1 >= b0
    b0, b1, depth, base = b0[keep], b1[keep], depth[keep], base[keep]
    zbuf = np.full(H * W * sub, np.inf)

    def cover(b0, b1, depth, base, k):
        b = np.minimum(b0 + k, b1)                      # short spans repeat their last bin (harmless)
        inside = (b >= 0) & (b < W * sub)
        np.minimum.at(zbuf, (base + b)[inside], depth[inside])

    for k in range(3):                                  # a pixel and most pairs span at most 3 bins
        cover(b0, b1, depth, base, k)
    steep = b1 - b0 > 2
    for k in range(3, int((b1 - b0).max(initial=0)) + 1):
        cover(b0[steep], b1[steep], depth[steep], base[steep], k)
    bx = np.rint(X).astype(np.int64)
    query = valid & (z > row_near + jump_m) & (bx >= 0) & (bx < W * sub)
    covered[query] = zbuf[(rows + bx)[query]] < z[query] - jump_m
    return covered


def _edges(z: np.ndarray, valid: np.ndarray, jump_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Depth-edge pixels (a 4-neighbour more than `jump_m` away, nothing counting as 0) and, per
    pixel, the depth of its valid neighbour across the largest step (0 where none)."""
    pad = np.pad(np.where(valid, z, 0.0), 1, mode="edge")
    jumps = np.zeros(z.shape, dtype=bool)
    best_step = np.zeros(z.shape)
    other = np.zeros(z.shape)
    for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        nb = pad[1 + dy:1 + dy + z.shape[0], 1 + dx:1 + dx + z.shape[1]]
        step = np.abs(nb - z)
        jumps |= step > jump_m
        better = (nb > 0) & (step > best_step)
        best_step = np.where(better, step, best_step)
        other = np.where(better, nb, other)
    other = np.where(best_step > jump_m, other, 0.0)
    return jumps, other


@dataclass
class SensorTrace:
    """Which pixels each effect touched in one `apply_sensor` call (bool HxW each), for tests and reports."""

    stereo_shadow: np.ndarray
    edge: np.ndarray
    edge_holes: np.ndarray
    flying: np.ndarray
    projector_shadow: np.ndarray
    projector_holes: np.ndarray
    stray: np.ndarray
    dropouts: np.ndarray
    out_of_range: np.ndarray

    def shares(self, valid: np.ndarray | None = None) -> dict[str, float]:
        """Each effect's share of the (valid) pixels."""
        n = float(valid.sum()) if valid is not None else float(self.edge.size)
        return {k: float(v.sum()) / max(n, 1.0) for k, v in self.__dict__.items()}


def apply_sensor(depth_m: np.ndarray, incidence_cos: np.ndarray, rng: np.random.Generator,
                 model: SensorModel = SensorModel(), image_focal_px: float | None = None,
                 trace: list | None = None) -> np.ndarray:
    """(H,W) float32 depth as the camera reports it (0 = no depth) for true depth `depth_m`.

    `incidence_cos` is |cos| of the angle between each pixel's ray and the surface normal.
    `image_focal_px` is the focal length of the image the depth is drawn in (the shadows are
    widths in that image; the synthetic camera passes its own); without it the depth imager's.
    When `trace` is a list, a `SensorTrace` of the pixels each effect touched is appended to it.
    """
    z = np.asarray(depth_m).astype(np.float64)
    if z.ndim != 2 or np.shape(incidence_cos) != z.shape:
        raise InputError(f"apply_sensor needs an HxW depth and an incidence image of the same shape, "
                         f"got {z.shape} and {np.shape(incidence_cos)}")
    valid = z > 0
    # Noise grows with z^2 and at grazing incidence (the stereo match smears across the slope).
    sigma = model.rms_at(z) / np.sqrt(np.clip(incidence_cos, model.grazing_cos_floor, 1.0))
    noisy = z + rng.normal(0.0, 1.0, z.shape) * sigma
    noisy = _quantise(noisy, model.quantisation_m)

    focal = model.shadow_focal_px or image_focal_px or model.focal_px
    # Stereo shadow: a background pixel the right imager (baseline along +x) cannot see.
    covered = _occluded(z, valid, focal, model.baseline_m, model.edge_jump_m, model.shadow_method) \
        if model.shadow else np.full(z.shape, False)
    # Depth edges: the matcher fails where depth jumps by more than a couple of centimetres.
    jumps, other = _edges(z, valid, model.edge_jump_m)
    edge_holes = jumps & (rng.random(z.shape) < model.edge_hole_p)
    dropouts = rng.random(z.shape) < model.dropout_p
    # The effects below draw only when they are on, so that a model without them (LEGACY) draws
    # exactly what the model before them drew.
    nothing = np.full(z.shape, False)
    flying = stray = projector_holes = nothing
    projector_shadow = nothing
    if model.flying_pixel_p > 0:
        # A mixed pixel: the correlation window straddles the edge and finds a disparity between
        # the near and the far surface's, so the point lies on its own ray between the two.
        flying = jumps & ~edge_holes & (other > 0) & valid & (rng.random(z.shape) < model.flying_pixel_p)
        alpha = rng.random(z.shape)
        noisy = np.where(flying, _quantise(z + alpha * (other - z), model.quantisation_m), noisy)
    if model.projector_shadow_hole_p > 0 and model.projector_offset_m > 0:
        projector_shadow = _occluded(z, valid, focal, model.projector_offset_m, model.edge_jump_m, model.shadow_method)
        projector_holes = projector_shadow & (rng.random(z.shape) < model.projector_shadow_hole_p)
    if model.stray_p > 0:
        # A false match anywhere in the search window nearer than the surface.
        stray = valid & ~flying & (rng.random(z.shape) < model.stray_p)
        lo = model.min_depth_m
        wrong = lo + rng.random(z.shape) * np.maximum(z - lo, 0.0)
        noisy = np.where(stray, _quantise(wrong, model.quantisation_m), noisy)
        stray = stray & (noisy < z)
    out_of_range = (noisy < model.min_depth_m) | (noisy > model.max_depth_m)
    noisy[~valid | covered | edge_holes | dropouts | projector_holes | out_of_range] = 0.0
    if trace is not None:
        holes = ~valid | covered | edge_holes | dropouts | projector_holes | out_of_range
        trace.append(SensorTrace(covered & valid, jumps & valid, edge_holes & valid, flying & ~holes,
                                 projector_shadow & valid, projector_holes & valid, stray & ~holes,
                                 dropouts & valid, out_of_range & valid))
    return noisy.astype(np.float32)


def _quantise(z: np.ndarray, step_m: float) -> np.ndarray:
    return np.round(z / step_m) * step_m if step_m > 0 else z


def spill_mask(mask: np.ndarray, rng: np.random.Generator | int, ring_px: tuple[float, float] = (1, 4)) -> np.ndarray:
    """The mask a detector gives: the true `mask` grown by a seeded, irregular ring `ring_px` wide.

    Every pixel within ring_px[0] of the mask is added, none beyond ring_px[1]; between them the
    ring's width varies smoothly around the object (a random field about 24 px in correlation
    length), so the mask spills unevenly onto the table as a detector's does.
    """
    m = np.asarray(mask, dtype=bool)
    lo, hi = float(ring_px[0]), float(ring_px[1])
    if m.ndim != 2:
        raise InputError(f"spill_mask needs an HxW mask, got shape {m.shape}")
    if not 0 <= lo <= hi:
        raise InputError(f"ring_px = {ring_px}: give (inner, outer) pixels with 0 <= inner <= outer")
    rng = np.random.default_rng(rng)
    if not m.any():
        return m.copy()
    dist = ndimage.distance_transform_edt(~m)
    cell = 24                                           # px between the random field's knots (assumption)
    knots = rng.random((m.shape[0] // cell + 2, m.shape[1] // cell + 2))
    field = ndimage.zoom(knots, cell, order=1)[:m.shape[0], :m.shape[1]]
    width = lo + (hi - lo) * field
    return m | (dist <= width)
