"""The synthetic D435i's depth error model: z^2 noise, flying pixels, shadows, stray points, conditions, spilled masks."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from gripsense.camera.frame import D435I_COLOR_640X480, Intrinsics
from gripsense.camera.sensor import (IDEAL, LEGACY, SENSOR_CONDITIONS, SensorModel, apply_sensor, spill_mask)
from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view, render
from gripsense.errors import InputError
from gripsense.objects import OBJECTS, get_object

SMALL = Intrinsics(160, 120, 154.0, 154.0, 79.5, 59.5)
REFERENCE = Path(__file__).parent / "data" / "catalogue_renders_1c3a382.npz"


def _table(height_m: float, intr: Intrinsics = D435I_COLOR_640X480):
    """A bare table seen straight down from `height_m`: true depth and incidence."""
    r = render([], overhead_view(0.3, 0.0, height_m), intr, np.random.default_rng(0))
    return r.depth_m, r.incidence_cos


def _step(near_m=0.30, far_m=0.45, cols=(160, 210), shape=(40, 300)):
    """A synthetic depth step: a bar at `near_m` over a background at `far_m`, facing the camera."""
    z = np.full(shape, far_m, dtype=np.float32)
    z[:, cols[0]:cols[1]] = near_m
    return z, np.ones(shape)


def test_named_conditions_and_their_rms_at_the_working_distance():
    assert {"ideal", "d435i", "rms1mm", "rms2mm", "legacy"} <= set(SENSOR_CONDITIONS)
    assert SENSOR_CONDITIONS["d435i"] == SensorModel()
    assert SENSOR_CONDITIONS["rms1mm"].rms_at(0.45) == pytest.approx(0.001)
    assert SENSOR_CONDITIONS["rms2mm"].rms_at(0.45) == pytest.approx(0.002)
    # The other effects stay nominal under a different noise level.
    assert replace(SENSOR_CONDITIONS["rms2mm"], subpixel_rms_px=0.08) == SensorModel()
    nominal = SensorModel()
    assert nominal.flying_pixel_p > 0 and nominal.stray_p > 0 and nominal.projector_shadow_hole_p > 0
    assert 0.0007 < nominal.rms_at(0.45) < 0.001        # Intel's formula: about 0.85 mm at 45 cm
    with pytest.raises(InputError, match="probability"):
        SensorModel(stray_p=1.5)
    with pytest.raises(InputError, match="rms_m"):
        SensorModel().with_rms_at(-0.001)


@pytest.mark.parametrize("condition", ["d435i", "rms1mm", "rms2mm"])
def test_noise_rms_on_a_flat_table_matches_the_model_and_grows_with_z_squared(condition):
    model = replace(SENSOR_CONDITIONS[condition], quantisation_m=0.0)     # the stereo noise alone
    measured = {}
    for z in (0.30, 0.45, 0.60):
        depth, cos = _table(z)
        trace = []
        out = apply_sensor(depth, cos, np.random.default_rng(7), model, image_focal_px=615.0, trace=trace)
        centre = np.zeros(depth.shape, bool)
        centre[140:340, 220:420] = True                  # near the optical axis: incidence ~1
        ok = centre & (out > 0) & ~trace[0].stray & ~trace[0].flying
        measured[z] = float(np.sqrt(np.mean((out[ok] - depth[ok]) ** 2)))
        assert measured[z] == pytest.approx(float(model.rms_at(z)), rel=0.04)
    assert measured[0.60] / measured[0.30] == pytest.approx(4.0, rel=0.08)
    # With the 1 mm depth unit the RMS is the noise and the rounding together.
    depth, cos = _table(0.45)
    out = apply_sensor(depth, cos, np.random.default_rng(7), replace(model, stray_p=0.0, dropout_p=0.0))
    q = SENSOR_CONDITIONS[condition].quantisation_m
    quantised = apply_sensor(depth, cos, np.random.default_rng(7), replace(SENSOR_CONDITIONS[condition],
                                                                            stray_p=0.0, dropout_p=0.0))
    ok = (quantised > 0)[140:340, 220:420]
    err = (quantised - depth)[140:340, 220:420][ok]
    assert np.allclose(quantised[quantised > 0] / q, np.round(quantised[quantised > 0] / q), atol=1e-3)
    assert np.sqrt(np.mean(err ** 2)) == pytest.approx(np.sqrt(model.rms_at(0.45) ** 2 + q * q / 12), rel=0.08)
    assert out.dtype == np.float32


def test_noise_grows_at_grazing_incidence():
    depth = np.full((200, 200), 0.45, np.float32)
    model = replace(SensorModel(), quantisation_m=0.0, stray_p=0.0, dropout_p=0.0)
    flat = apply_sensor(depth, np.ones(depth.shape), np.random.default_rng(1), model)
    slope = apply_sensor(depth, np.full(depth.shape, 0.25), np.random.default_rng(1), model)
    assert (slope - depth).std() == pytest.approx(2.0 * (flat - depth).std(), rel=0.05)   # 1/sqrt(0.25)


def test_flying_pixels_sit_only_on_depth_edges_between_the_two_surfaces():
    box = get_object("box")
    r = render([Placement(box, 0.3, 0.0, 0.4)], overhead_view(0.3, 0.0, 0.45), D435I_COLOR_640X480,
               np.random.default_rng(0))
    trace = []
    out = apply_sensor(r.depth_m, r.incidence_cos, np.random.default_rng(3), SensorModel(), 615.0, trace)
    t = trace[0]
    assert t.flying.sum() > 100
    assert not (t.flying & ~t.edge).any()                # only where a neighbour is a step away
    # Between the near and the far surface: the min and max true depth of the pixel's 4-neighbourhood.
    cross = ndimage.generate_binary_structure(2, 1)
    lo = ndimage.grey_erosion(r.depth_m, footprint=cross)
    hi = ndimage.grey_dilation(r.depth_m, footprint=cross)
    q = SensorModel().quantisation_m / 2 + 1e-6
    f = t.flying
    assert np.all(out[f] >= lo[f] - q) and np.all(out[f] <= hi[f] + q)
    # They are really mixed: most are more than 3 noise sigmas off their own surface.
    assert np.mean(np.abs(out[f] - r.depth_m[f]) > 3 * SensorModel().rms_at(0.45) + q) > 0.8
    # Without flying pixels none of it happens.
    none = []
    apply_sensor(r.depth_m, r.incidence_cos, np.random.default_rng(3), replace(SensorModel(), flying_pixel_p=0.0),
                 615.0, none)
    assert not none[0].flying.any()


def test_stray_points_lie_between_the_camera_and_the_surface():
    depth, cos = _table(0.45)
    trace = []
    model = SensorModel()
    out = apply_sensor(depth, cos, np.random.default_rng(5), model, 615.0, trace)
    s = trace[0].stray
    n = depth.size
    expected = model.stray_p * n
    assert abs(s.sum() - expected) < 5 * np.sqrt(expected)          # 0.2 % of the pixels, binomially
    assert np.all(out[s] >= model.min_depth_m - 1e-6) and np.all(out[s] < depth[s])
    # In the point cloud they float above the table, spread over the whole depth window.
    assert np.median(depth[s] - out[s]) > 0.05
    # Nowhere else does the camera report depth in front of the surface by more than the noise.
    rest = (out > 0) & ~s
    assert np.all(out[rest] > depth[rest] - 7 * model.rms_at(depth[rest]) - 0.0005)


def test_stereo_and_projector_shadows_are_where_the_geometry_puts_them():
    near, far, left, right = 0.30, 0.45, 160, 210
    z, cos = _step(near, far, (left, right))
    f = 615.0
    model = replace(SensorModel(), edge_hole_p=0.0, flying_pixel_p=0.0, stray_p=0.0, dropout_p=0.0,
                    projector_shadow_hole_p=1.0)
    trace = []
    out = apply_sensor(z, cos, np.random.default_rng(0), model, f, trace)
    t = trace[0]
    # The right imager (50 mm to the right) cannot see f*B*(1/near - 1/far) pixels left of the
    # bar's edge (half a pixel left of its first pixel's centre).
    width = f * model.baseline_m * (1 / near - 1 / far)
    cols = np.nonzero(t.stereo_shadow[0])[0]
    assert cols.min() == pytest.approx(left - 0.5 - width, abs=1.0) and cols.max() == left - 1
    assert np.all(t.stereo_shadow == t.stereo_shadow[0])           # every row alike
    # The projector, 25 mm to the right, leaves a narrower shadow on the same side.
    pwidth = f * model.projector_offset_m * (1 / near - 1 / far)
    pcols = np.nonzero(t.projector_shadow[0])[0]
    assert pcols.min() == pytest.approx(left - 0.5 - pwidth, abs=1.0) and pcols.max() == left - 1
    # Nothing on the right of the bar, nothing on the bar itself, and the shadow is holes.
    assert not (t.stereo_shadow[:, left:] | t.projector_shadow[:, left:]).any()
    assert np.all(out[t.stereo_shadow] == 0) and np.all(out[:, left:] > 0)
    # Edge holes only along the two depth edges.
    holes = []
    apply_sensor(z, cos, np.random.default_rng(0), replace(SensorModel(), shadow=False), f, holes)
    edge_cols = np.unique(np.nonzero(holes[0].edge_holes)[1])
    assert set(edge_cols) <= {left - 1, left, right - 1, right} and len(edge_cols) >= 3


def test_projector_shadow_adds_holes_beside_a_thin_tall_object():
    # A thin pole near the camera: its shadows are as narrow as it is, and the projector's falls
    # apart from the right imager's (the rule before issue 11 shadowed everything in between).
    z, cos = _step(0.20, 0.45, (200, 204))
    model = replace(SensorModel(), edge_hole_p=0.0, flying_pixel_p=0.0, stray_p=0.0, dropout_p=0.0,
                    projector_shadow_hole_p=1.0)
    trace = []
    out = apply_sensor(z, cos, np.random.default_rng(0), model, 615.0, trace)
    stereo = np.nonzero(trace[0].stereo_shadow[0])[0]
    f, lands = 615.0, lambda b, zz: b * 615.0 / zz
    # Background u is hidden where it lands on the pole: u - f*b/far in [199.5, 203.5] - f*b/near.
    for offset, cols in ((model.baseline_m, stereo), (model.projector_offset_m, np.nonzero(trace[0].projector_shadow[0])[0])):
        lo = 199.5 - lands(offset, 0.20) + lands(offset, 0.45)
        assert cols.min() == pytest.approx(lo, abs=1.0) and cols.max() - cols.min() <= 4
    extra = trace[0].projector_holes & ~trace[0].stereo_shadow
    assert extra.any() and np.all(out[extra] == 0)
    legacy = []
    apply_sensor(z, cos, np.random.default_rng(0), replace(model, shadow_method="ordering"), 615.0, legacy)
    assert legacy[0].stereo_shadow[0].sum() > 50


def test_seeded_and_reproducible():
    depth, cos = _table(0.45, SMALL)
    a = apply_sensor(depth, cos, np.random.default_rng(9))
    b = apply_sensor(depth, cos, np.random.default_rng(9))
    c = apply_sensor(depth, cos, np.random.default_rng(10))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    p = Placement(get_object("paper_cup"), 0.3, 0.0, 0.2)
    T = overhead_view(0.3, 0.0, 0.4)
    f1 = SyntheticCamera(p, T, seed=2, intrinsics=SMALL, sensor=SENSOR_CONDITIONS["rms2mm"]).capture()
    f2 = SyntheticCamera(p, T, seed=2, intrinsics=SMALL, sensor=SENSOR_CONDITIONS["rms2mm"]).capture()
    assert np.array_equal(f1.depth_m, f2.depth_m)


def test_ideal_returns_the_exact_depth():
    p = Placement(get_object("bottle"), 0.3, 0.0, 0.2)
    T = overhead_view(0.3, 0.0, 0.45, tilt_rad=0.3)
    ideal = SyntheticCamera(p, T, seed=1, intrinsics=SMALL, sensor=IDEAL).capture()
    exact = SyntheticCamera(p, T, seed=1, intrinsics=SMALL, noise=False).capture()
    assert np.array_equal(ideal.depth_m, exact.depth_m) and (ideal.depth_m > 0).all()
    depth, cos = _table(0.45, SMALL)
    assert np.array_equal(apply_sensor(depth, cos, np.random.default_rng(0), SENSOR_CONDITIONS["ideal"]), depth)


def test_default_camera_sees_the_nominal_d435i_and_noise_false_is_exact():
    p = Placement(get_object("box"), 0.3, 0.0, 0.2)
    T = overhead_view(0.3, 0.0, 0.45)
    cam = SyntheticCamera(p, T, seed=1, intrinsics=SMALL)
    assert cam.sensor == SensorModel()
    explicit = SyntheticCamera(p, T, seed=1, intrinsics=SMALL, sensor=SensorModel()).capture()
    assert np.array_equal(cam.capture().depth_m, explicit.depth_m)
    with pytest.raises(InputError, match="SensorModel"):
        SyntheticCamera(p, T, seed=1, sensor="d435i")


def test_legacy_condition_reproduces_the_model_before_issue_11_exactly():
    # The reference holds main's frames at 1c3a382 (before this model), depth in mm as uint16.
    ref = np.load(REFERENCE)
    for k, (name, spec) in enumerate(OBJECTS.items()):
        p = Placement(spec, 0.27 + 0.01 * k, -0.02 * k, 0.3 + 0.7 * k)
        for view, T in (("down", overhead_view(p.x_m, p.y_m, 0.42)),
                        ("tilt", overhead_view(p.x_m, p.y_m, 0.40, tilt_rad=0.35, azimuth_rad=0.2))):
            f = SyntheticCamera(p, T, seed=11 + k, intrinsics=SMALL, sensor=LEGACY).capture()
            assert np.array_equal(np.round(f.depth_m * 1000).astype(np.uint16), ref[f"{name}_{view}_noisy_mm"]), (name, view)


def test_spill_mask_adds_only_an_irregular_ring_of_one_to_four_pixels():
    mask = np.zeros((120, 160), bool)
    mask[40:80, 50:110] = True
    mask[30:40, 70:80] = True
    spilled = spill_mask(mask, 3)
    assert np.all(spilled[mask])                                   # contains the mask
    dist = ndimage.distance_transform_edt(~mask)
    added = spilled & ~mask
    assert added.any() and dist[added].max() <= 4.0 + 1e-9         # never beyond 4 px
    assert np.all(spilled[(dist > 0) & (dist <= 1.0)])              # at least 1 px all round
    # Irregular: around the outline the ring's width varies between the bounds.
    outside = ndimage.distance_transform_edt(~added & ~mask)
    widths = []
    for y, x in zip(*np.nonzero(mask & ~ndimage.binary_erosion(mask))):
        ray = dist[max(y - 5, 0):y + 6, max(x - 5, 0):x + 6][added[max(y - 5, 0):y + 6, max(x - 5, 0):x + 6]]
        widths.append(ray.max() if len(ray) else 0.0)
    assert max(widths) - min(widths) > 1.5 and outside.max() > 0
    assert np.array_equal(spill_mask(mask, 3), spilled) and not np.array_equal(spill_mask(mask, 4), spilled)
    assert np.array_equal(spill_mask(mask, 0, ring_px=(0, 0)), mask)
    assert not spill_mask(np.zeros((10, 10), bool), 0).any()
    with pytest.raises(InputError, match="ring_px"):
        spill_mask(mask, 0, ring_px=(4, 1))
