"""The parametric object family and general rest poses: every family renders, rests on the table, where its pose says."""

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gripsense.camera import shapes
from gripsense.camera.frame import Intrinsics
from gripsense.camera.sensor import SENSOR_CONDITIONS
from gripsense.camera.synthetic import Placement, SyntheticCamera, overhead_view
from gripsense.errors import InputError
from gripsense.family import FAMILIES, allowed_rests, draw_object, draw_placement, draw_view, family_ranges
from gripsense.objects import OBJECTS, get_object
from gripsense.perception.pointcloud import object_cloud

SMALL = Intrinsics(160, 120, 154.0, 154.0, 79.5, 59.5)
QUARTER = Intrinsics(320, 240, 307.5, 307.5, 159.5, 119.5)
REFERENCE = Path(__file__).parent / "data" / "catalogue_renders_1c3a382.npz"
DIRECTIONS = np.random.default_rng(0).normal(size=(400, 3))
DIRECTIONS /= np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)


def _outside_hull_m(spec, placement, cloud):
    """How far the cloud reaches beyond the object's convex hull (m; <= 0 inside), in its own frame."""
    T = placement.T_base_object
    local = (cloud - T[:3, 3]) @ T[:3, :3]
    return max(float((local @ w).max() - shapes.support(spec, w)) for w in DIRECTIONS)


def _surface_samples(spec, n=4000, seed=0):
    """Points on the object's hull, sampled independently of the support function (local frame)."""
    rng = np.random.default_rng(seed)
    circles, points, sphere = shapes._hull_parts(spec)
    out = [points]
    a = rng.uniform(0, 2 * np.pi, n)
    for z, r in circles:
        out.append(np.stack([r * np.cos(a), r * np.sin(a), np.full(n, z)], axis=1))
    if sphere is not None:
        v = rng.normal(size=(n, 3))
        out.append(np.asarray(sphere[0]) + sphere[1] * v / np.linalg.norm(v, axis=1, keepdims=True))
    return np.vstack(out)


CASES = [(family, rest) for family in FAMILIES for rest in allowed_rests(draw_object(family, 0))]


@pytest.mark.parametrize("family,rest", CASES)
def test_every_family_and_rest_renders_on_its_true_geometry(family, rest):
    spec = draw_object(family, 1)
    placement = draw_placement(spec, 2, rests=(rest,))
    T = draw_view(placement, 3)
    ideal = SyntheticCamera(placement, T, seed=4, intrinsics=QUARTER, sensor=SENSOR_CONDITIONS["ideal"]).capture()
    assert ideal.truth.mask.sum() > 30
    cloud = object_cloud(ideal, ideal.truth.mask, T)
    assert _outside_hull_m(spec, placement, cloud) < 1e-4           # exact depth: on or inside the hull
    geo = placement.geometry()
    assert cloud[:, 2].max() <= geo.top_height_m + 1e-4 and cloud[:, 2].min() >= -1e-4
    # Seen through the D435i's noise, shadows and holes (its flying and stray points are off here,
    # being meant to leave the surface) the cloud lies there within the noise.
    sensor = replace(SENSOR_CONDITIONS["d435i"], flying_pixel_p=0.0, stray_p=0.0)
    noisy = SyntheticCamera(placement, T, seed=4, intrinsics=QUARTER, sensor=sensor).capture()
    ncloud = object_cloud(noisy, noisy.truth.mask, T)
    Tb = placement.T_base_object
    local = (ncloud - Tb[:3, 3]) @ Tb[:3, :3]
    sigma = float(SENSOR_CONDITIONS["d435i"].rms_at(np.linalg.norm(T[:3, 3] - geo.centre_m)))
    worst = np.max([local @ w - shapes.support(spec, w) for w in DIRECTIONS], axis=0)
    assert np.mean(worst < 4 * sigma + 0.0005) > 0.99


@pytest.mark.parametrize("family,rest", CASES)
def test_every_rest_pose_stands_on_the_table(family, rest):
    spec = draw_object(family, 5)
    placement = draw_placement(spec, 6, rests=(rest,))
    T = placement.T_base_object
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3)) and np.isclose(np.linalg.det(T[:3, :3]), 1.0)
    pts = _surface_samples(spec) @ T[:3, :3].T + T[:3, 3]
    assert pts[:, 2].min() >= -0.0005 and pts[:, 2].min() < 0.0005  # lowest point on the table
    geo = placement.geometry()
    assert abs(geo.lowest_z_m) < 1e-9 and geo.top_height_m == pytest.approx(pts[:, 2].max(), abs=0.0005)
    # (x_m, y_m) is the centre of the local z extent, and the footprint holds every sample.
    mid = T[:3, :3] @ [0, 0, spec.top_height_m / 2] + T[:3, 3]
    assert np.allclose(mid[:2], [placement.x_m, placement.y_m], atol=1e-9)
    P = geo.footprint_xy
    edges = np.roll(P, -1, axis=0) - P
    cross = edges[:, 0][:, None] * (pts[:, 1][None, :] - P[:, 1][:, None]) - \
        edges[:, 1][:, None] * (pts[:, 0][None, :] - P[:, 0][:, None])
    assert np.all(cross >= -1e-5 * np.linalg.norm(edges, axis=1)[:, None])   # counter-clockwise, all inside


def test_rest_poses_match_closed_form_heights():
    box = draw_object("box", 0, length_m=0.12, width_m=0.08, height_m=0.05)
    tilt = np.radians(15)
    tilted = Placement(box, 0.3, 0.0, 0.7, "upright", tilt, 0.0)     # about the box's x axis: on a long edge
    assert tilted.geometry().top_height_m == pytest.approx(0.08 * np.sin(tilt) + 0.05 * np.cos(tilt), abs=1e-9)
    can = draw_object("can", 0, radius_m=0.03, height_m=0.12)
    lying = Placement(can, 0.3, 0.0, 0.2, "lying")
    assert lying.geometry().top_height_m == pytest.approx(0.06, abs=1e-9)
    assert abs(lying.geometry().axes[2, 2]) < 1e-9                 # the axis lies horizontal
    assert lying.geometry().footprint_width_m == pytest.approx(0.06, abs=1e-4)
    cup = draw_object("cup", 0, radius_m=0.04, bottom_ratio=0.7, height_m=0.09)
    down = Placement(cup, 0.3, 0.0, 0.0, "inverted")
    assert down.geometry().top_height_m == pytest.approx(0.09, abs=1e-9)
    side = Placement(cup, 0.3, 0.0, 0.0, "lying")
    rise = np.arctan2(0.04 + shapes.CUP_LIP_WIDTH_M - 0.028, 0.09)
    assert side.geometry().axes[2, 2] == pytest.approx(np.sin(rise), abs=1e-9)   # lies on its slanted side
    prism = draw_object("prism", 0, sides=(6,), radius_m=0.04, height_m=0.1)
    on_face = Placement(prism, 0.3, 0.0, 0.0, "lying")
    assert on_face.geometry().top_height_m == pytest.approx(2 * 0.04 * np.cos(np.pi / 6), abs=1e-9)


def test_lying_inverted_and_tilted_render_where_the_pose_says():
    # A lying bottle seen from above: the cloud's top is its body radius, its long axis along the pose's.
    bottle = draw_object("bottle", 3, radius_m=0.035, height_m=0.22)
    p = Placement(bottle, 0.29, 0.01, 0.6, "lying")
    T = overhead_view(0.29, 0.01, 0.45)
    f = SyntheticCamera(p, T, seed=0, noise=False).capture()
    cloud = object_cloud(f, f.truth.mask, T)
    assert cloud[:, 2].max() == pytest.approx(0.07, abs=0.0005)
    xy = cloud[:, :2] - cloud[:, :2].mean(axis=0)
    major = np.linalg.svd(xy, full_matrices=False)[2][0]
    axis = p.T_base_object[:2, 2]
    assert abs(major @ axis) > np.cos(np.radians(2))
    # A lying can seen obliquely from its end: every point is on its side or its closed end discs,
    # never inside it.
    can = draw_object("can", 1, radius_m=0.033, height_m=0.115)
    p = Placement(can, 0.30, 0.0, 0.0, "lying")                      # axis along base +x
    T = overhead_view(0.30, 0.0, 0.40, tilt_rad=0.6, azimuth_rad=0.0)  # camera back along -x, seeing the base
    f = SyntheticCamera(p, T, seed=0, noise=False).capture()
    Tb = p.T_base_object
    local = (object_cloud(f, f.truth.mask, T) - Tb[:3, 3]) @ Tb[:3, :3]
    on_side = np.abs(np.hypot(local[:, 0], local[:, 1]) - 0.033) < 1e-4
    on_end = (np.abs(local[:, 2]) < 1e-4) | (np.abs(local[:, 2] - 0.115) < 1e-4)
    assert np.all(on_side | on_end) and (np.abs(local[:, 2]) < 1e-4).sum() > 100
    # An inverted cup seen from above shows its closed floor at the bottom of a 10 mm well.
    cup = get_object("paper_cup")
    q = Placement(cup, 0.3, 0.0, 0.0, "inverted")
    T = overhead_view(0.3, 0.0, 0.40)
    f = SyntheticCamera(q, T, seed=0, noise=False).capture()
    centre = object_cloud(f, f.truth.mask & (np.hypot(*np.meshgrid(np.arange(640) - 319.5, np.arange(480) - 239.5)) < 20), T)
    assert np.allclose(centre[:, 2], cup.height_m - shapes.CUP_BOTTOM_RECESS_M, atol=1e-4)
    upright = SyntheticCamera(Placement(cup, 0.3, 0.0), T, seed=0, noise=False).capture()
    assert upright.depth_m[240, 320] > f.depth_m[240, 320] + 0.07     # upright: down into the open cup


def test_catalogue_objects_render_exactly_as_before_issue_11():
    # main's renders at 1c3a382, noise off: depth, mask and colour, pixel for pixel.
    ref = np.load(REFERENCE)
    for k, (name, spec) in enumerate(OBJECTS.items()):
        p = Placement(spec, 0.27 + 0.01 * k, -0.02 * k, 0.3 + 0.7 * k)
        assert np.array_equal(p.T_base_object[:3, 3], [p.x_m, p.y_m, 0.0])
        for view, T in (("down", overhead_view(p.x_m, p.y_m, 0.42)),
                        ("tilt", overhead_view(p.x_m, p.y_m, 0.40, tilt_rad=0.35, azimuth_rad=0.2))):
            f = SyntheticCamera(p, T, seed=11 + k, intrinsics=SMALL, noise=False).capture()
            assert np.array_equal(f.depth_m, ref[f"{name}_{view}_depth"]), (name, view)
            assert np.array_equal(f.truth.mask, ref[f"{name}_{view}_mask"]), (name, view)
            assert hashlib.sha256(f.color_rgb.tobytes()).hexdigest() == str(ref[f"{name}_{view}_rgb_sha"])


def test_draws_are_seeded_and_ranges_can_be_overridden():
    for family in FAMILIES:
        a, b, c = draw_object(family, 7), draw_object(family, 7), draw_object(family, 8)
        assert a == b and a != c and a.family == family and a.name == f"drawn_{family}"
        assert a.name not in OBJECTS and 0.001 < a.mass_kg < 2.0 and 0.2 <= a.friction_mu <= 0.9
        assert draw_placement(a, 3) == draw_placement(a, 3) != draw_placement(a, 4)
    boxes = [draw_object("box", s, length_m=(0.15, 0.18), height_m=0.03) for s in range(20)]
    assert all(0.15 <= b.size_m[0] <= 0.18 and b.size_m[2] == 0.03 for b in boxes)
    assert {draw_object("prism", s, sides=(5, 8)).sides for s in range(30)} == {5, 8}
    cups = [draw_object("cup", s) for s in range(20)]
    assert all(c.crush_force_n is not None and 0.005 <= c.mass_kg <= 0.012 for c in cups)
    bottles = [draw_object("bottle", s, radius_m=0.032, height_m=0.21) for s in range(40)]
    assert 0.015 <= min(b.mass_kg for b in bottles) and max(b.mass_kg for b in bottles) <= 0.7
    assert family_ranges("box", width_m=0.05)["width_m"] == (0.05, 0.05)
    with pytest.raises(InputError, match="no range 'radius_m'"):
        draw_object("box", 0, radius_m=0.1)
    with pytest.raises(InputError, match="unknown family"):
        draw_object("teapot", 0)
    with pytest.raises(InputError, match="low <= high"):
        draw_object("box", 0, length_m=(0.2, 0.1))


def test_placements_take_only_the_rests_a_shape_allows():
    ball = draw_object("sphere", 0)
    assert {draw_placement(ball, s, rests=("upright", "lying")).rest for s in range(10)} == {"upright"}
    with pytest.raises(InputError, match="cannot rest"):
        draw_placement(ball, 0, rests=("lying",))
    with pytest.raises(InputError, match="unknown rest"):
        draw_placement(ball, 0, rests=("floating",))
    box = draw_object("box", 0)
    tilts = [draw_placement(box, s, rests=("tilted",)) for s in range(20)]
    assert all(np.radians(5) <= t.tilt_rad <= np.radians(20) and t.rest == "upright" for t in tilts)
    cup = draw_object("cup", 0)
    assert {draw_placement(cup, s).rest for s in range(30)} == {"upright", "inverted", "lying"}
    area = ((0.25, 0.26), (0.0, 0.01))
    p = draw_placement(cup, 1, area=area)
    assert 0.25 <= p.x_m <= 0.26 and 0.0 <= p.y_m <= 0.01
    with pytest.raises(InputError, match="rest pose"):
        Placement(cup, 0.3, 0.0, 0.0, "sideways")
    # Old callers: Placement(spec, x, y, yaw) is the upright pose, exactly as before.
    old = Placement(get_object("box"), 0.3, 0.05, 0.7)
    c, s = np.cos(0.7), np.sin(0.7)
    assert old.upright and np.array_equal(old.T_base_object, [[c, -s, 0, 0.3], [s, c, 0, 0.05], [0, 0, 1, 0], [0, 0, 0, 1]])
