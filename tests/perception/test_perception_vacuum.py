"""The vacuum decision on analytic clouds and synthetic renders of the five paper objects."""

import numpy as np
import pytest

from gripsense.camera.synthetic import scene_camera
from gripsense.errors import ConfigError
from gripsense.perception.geometry import ransac_plane, statistical_inliers
from gripsense.perception.pointcloud import object_cloud
from gripsense.vacuum import VacuumParams, check


def _rect(w, h, spacing=0.001, z=0.05, noise=0.0005, seed=0):
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(-w / 2, w / 2, spacing), np.arange(-h / 2, h / 2, spacing))
    pts = np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]
    return pts + rng.normal(0, noise, pts.shape) * [0, 0, 1]


def test_flat_rectangle_gives_its_short_side_as_diameter():
    d = check(_rect(0.10, 0.06) + [0.3, 0.0, 0.0])
    assert d.suitable
    assert d.diameter_m == pytest.approx(0.06, abs=0.004)
    assert np.allclose(d.normal, [0, 0, 1], atol=0.01)
    assert np.allclose(d.grasp_point, [0.3, 0.0, 0.05], atol=0.003)


def test_small_face_is_below_the_threshold():
    d = check(_rect(0.03, 0.03))
    assert not d.suitable and d.diameter_m < 0.034
    assert d.planes and "cm <" in d.planes[0].reasons[0]


def test_ring_has_a_large_hull_but_no_surface_inside():
    theta = np.random.default_rng(0).uniform(0, 2 * np.pi, 3000)
    r = np.random.default_rng(1).uniform(0.038, 0.041, 3000)
    ring = np.c_[r * np.cos(theta), r * np.sin(theta), np.zeros(3000)]
    paper = check(ring, VacuumParams.paper())
    ours = check(ring)
    assert paper.suitable and paper.diameter_m > 0.07      # the paper's algorithm is fooled
    assert not ours.suitable and ours.diameter_m < 0.01


def test_gravity_priority_prefers_the_upward_face():
    top = _rect(0.06, 0.06, z=0.06)
    side = _rect(0.06, 0.05, z=0.0, seed=1)[:, [0, 2, 1]] + [0, 0.035, 0.03]   # a vertical face
    d = check(np.vstack([top, side]))
    assert len(d.planes) == 2
    assert d.planes[0].priority < d.planes[1].priority
    assert np.allclose(d.normal, [0, 0, 1], atol=0.02)
    assert d.planes[1].normal[1] > 0.99   # the side faces away from the object


def test_ransac_recovers_a_noisy_plane_and_stops_early():
    rng = np.random.default_rng(3)
    plane = _rect(0.1, 0.1, noise=0.001)
    outliers = rng.uniform(-0.05, 0.05, (len(plane) // 2, 3)) + [0, 0, 0.1]
    pts = np.vstack([plane, outliers])
    p = ransac_plane(pts, 0.003, rng=0)
    assert abs(p.normal[2]) > 0.9999
    assert abs(abs(p.offset) - 0.05) < 5e-4
    assert len(p.inliers) >= 0.99 * len(plane)
    assert p.iterations < 200


def test_statistical_inliers_drop_isolated_points():
    pts = np.vstack([_rect(0.05, 0.05), [[0.2, 0.2, 0.2], [-0.3, 0.1, 0.0]]])
    keep = statistical_inliers(pts)
    assert not keep[-1] and not keep[-2] and keep[:-2].mean() > 0.95


def test_too_few_points_and_bad_arrays():
    d = check(np.zeros((5, 3)))
    assert not d.suitable and "no object found" in d.reason
    nan_cloud = np.full((1000, 3), np.nan)
    assert "no object found" in check(nan_cloud).reason
    from gripsense.errors import InputError
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        check(np.zeros((10, 2)))
    with pytest.raises(ConfigError, match="circle"):
        VacuumParams(circle="biggest")
    with pytest.raises(ConfigError, match="unknown vacuum parameter"):
        VacuumParams.from_dict({"radius": 1})


def test_json_has_the_issue_keys():
    d = check(_rect(0.08, 0.08)).to_dict()
    assert {"suitable", "diameter_m", "grasp_point", "normal", "planes"} <= set(d)
    assert isinstance(d["suitable"], bool) and len(d["grasp_point"]) == 3
    assert np.isclose(np.linalg.norm(d["normal"]), 1, atol=1e-4)


@pytest.mark.parametrize("name,suitable", [("ball", False), ("bottle", False), ("paper_cup", False),
                                           ("box", True), ("wooden_block", True)])
def test_paper_fig3_decisions_on_synthetic_renders(name, suitable):
    f = scene_camera(name, seed=11).capture()
    pts = object_cloud(f, f.truth.mask, f.truth.T_base_camera)
    d = check(pts)
    assert d.suitable is suitable
    if suitable:
        assert np.allclose(d.normal, [0, 0, 1], atol=0.03)
        # The grasp point lies on the top face, near the object's axis.
        top = f.truth.T_base_object[:3, 3]
        assert np.hypot(*(d.grasp_point[:2] - top[:2])) < 0.01


def test_empty_mask_and_missing_depth_give_no_object_found():
    f = scene_camera("box", seed=2).capture()
    empty = np.zeros_like(f.truth.mask)
    pts = object_cloud(f, empty, f.truth.T_base_camera)
    assert pts.shape == (0, 3)
    assert "no object found" in check(pts).reason
    f.depth_m[f.truth.mask] = np.nan        # the camera saw nothing on the object
    assert "no object found" in check(object_cloud(f, f.truth.mask, f.truth.T_base_camera)).reason


def test_largest_circle_option_finds_room_the_hull_centre_misses():
    # An L-shaped face: the centre of the hull's extents lies near the notch's corner.
    big = _rect(0.10, 0.10)
    notch = (big[:, 0] > 0.0) & (big[:, 1] > -0.01)
    face = big[~notch]
    centre = check(face, VacuumParams(circle="hull_centre"))
    largest = check(face, VacuumParams(circle="largest"))
    assert largest.suitable and largest.diameter_m > centre.diameter_m + 0.01
    # The largest disc fits in the corner where the two arms meet (about 5.5 cm).
    assert largest.diameter_m == pytest.approx(0.055, abs=0.006)
    assert largest.grasp_point[0] < 0.0 and largest.grasp_point[1] < 0.0


def test_centre_of_mass_check_rejects_an_offset_suction_point():
    face = _rect(0.06, 0.06)
    far_com = np.array([0.10, 0.0, 0.0])
    assert check(face, VacuumParams(check_com=True), com=[0.0, 0.0, 0.0]).suitable
    d = check(face, VacuumParams(check_com=True, max_com_offset_m=0.02), com=far_com)
    assert not d.suitable and "centre of mass" in d.planes[0].reasons[0]


def test_decisions_are_reproducible_for_a_seed():
    f = scene_camera("paper_cup", seed=5).capture()
    pts = object_cloud(f, f.truth.mask, f.truth.T_base_camera)
    a, b = check(pts), check(pts)
    assert a.to_dict() == b.to_dict()
