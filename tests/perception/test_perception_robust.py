"""The geometry holds on the errors a real camera and mask make: stray points, noise, the table ring."""

import numpy as np
import pytest

from gripsense.perception.cloud_filter import CloudFilterParams, band_for, clean_object_cloud
from gripsense.vacuum import VacuumParams, check


def _box_cloud(size=(0.12, 0.09, 0.06), noise=0.001, spacing=0.002, seed=0, centre=(0.28, 0.0)):
    """What an overhead camera sees of an upright box: its top, a strip of one side, and a table ring."""
    rng = np.random.default_rng(seed)
    sx, sy, sz = size
    x, y = np.meshgrid(np.arange(-sx / 2, sx / 2, spacing), np.arange(-sy / 2, sy / 2, spacing))
    top = np.c_[x.ravel(), y.ravel(), np.full(x.size, sz)]
    yy, zz = np.meshgrid(np.arange(-sy / 2, sy / 2, spacing), np.arange(0.0, sz, spacing))
    side = np.c_[np.full(yy.size, sx / 2), yy.ravel(), zz.ravel()]
    a = rng.uniform(0, 2 * np.pi, 1500)
    r = rng.uniform(0.0, 0.006, 1500)
    ring = np.c_[(sx / 2 + r) * np.sign(np.cos(a)), sy / 2 * np.sin(a), np.zeros(1500)]
    pts = np.vstack([top, side, ring])
    pts[:, 2] += rng.normal(0.0, noise, len(pts))
    return pts + [centre[0], centre[1], 0.0]


def test_filter_removes_the_table_ring_and_a_stray_point_but_keeps_the_object():
    cloud = _box_cloud()
    stray = np.array([[0.28, 0.0, 0.08]])               # 2 cm above the box top
    cleaned = clean_object_cloud(np.vstack([cloud, stray]))
    assert cleaned.points[:, 2].min() > 0.002            # the ring is gone
    assert not np.any(np.all(np.isclose(cleaned.points, stray), axis=1))
    assert cleaned.removed_table >= 1000
    top = np.sum(cloud[:, 2] > 0.05)
    assert np.sum(cleaned.points[:, 2] > 0.05) >= 0.9 * top


def test_table_band_follows_the_noise_of_the_ring():
    rng = np.random.default_rng(1)
    quiet = band_for(rng.normal(0, 0.0008, 2000))
    noisy = band_for(rng.normal(0, 0.0016, 2000))
    assert quiet < noisy <= CloudFilterParams().max_band_m
    assert band_for(np.array([0.05, 0.06])) == CloudFilterParams().min_band_m   # no ring: the floor


def test_a_stray_point_above_the_box_does_not_block_the_cup():
    cloud = clean_object_cloud(_box_cloud()).points
    stray = np.array([[0.28, 0.0, 0.08]])
    d = check(np.vstack([cloud, stray]))       # check itself is given the stray point
    assert d.suitable, d.reason
    assert d.margin_m > 0.04


def test_a_real_obstacle_still_blocks():
    cloud = clean_object_cloud(_box_cloud()).points
    post = np.random.default_rng(2).normal([0.28, 0.0, 0.09], [0.004, 0.004, 0.01], (300, 3))   # a post on the box
    d = check(np.vstack([cloud, post]))
    blocked = [p for p in d.planes if p.clear is False]
    assert blocked and len(blocked[0].blocking_points) >= 10
    assert "above the suction point" in " ".join(blocked[0].reasons)


@pytest.mark.parametrize("noise", [0.001, 0.002])
def test_a_noisy_face_stays_one_face(noise):
    cloud = clean_object_cloud(_box_cloud(noise=noise, seed=3)).points
    d = check(cloud)
    assert d.suitable, d.reason
    assert d.planes[d.chosen].noise_m == pytest.approx(noise, rel=0.35)
    # No second plane parallel to the chosen one: the slabs of the face left with it.
    n = d.planes[d.chosen].normal
    assert sum(abs(p.normal @ n) > 0.99 for p in d.planes) == 1


def test_a_ball_cap_is_curved_not_flat():
    rng = np.random.default_rng(4)
    v = rng.normal(size=(20000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    ball = 0.034 * v[v[:, 2] > 0.2] + [0.3, 0.0, 0.034]
    ball[:, 2] += rng.normal(0, 0.002, len(ball))       # a noisy camera: the cap within 2.5 sigma is 5 cm
    d = check(ball)
    assert not d.suitable
    assert any("curved" in r for p in d.planes for r in p.reasons)
    paper_like = check(ball, VacuumParams(check_flatness=False, require_support=False))
    assert paper_like.diameter_m > 0.034                # what the check would say without flatness


def test_margin_is_reported_in_json():
    d = check(clean_object_cloud(_box_cloud()).points).to_dict()
    assert d["margin_m"] == pytest.approx(d["diameter_m"] - d["threshold_m"], abs=1e-5)
    assert {"margin_m", "noise_m", "sag_m", "blocking_points"} <= set(d["planes"][0])


def test_plot_title_says_what_stopped_the_cup(tmp_path):
    from gripsense.vacuum.plot import plot_decisions, verdict_line

    cloud = clean_object_cloud(_box_cloud()).points
    post = np.random.default_rng(2).normal([0.28, 0.0, 0.09], [0.004, 0.004, 0.01], (300, 3))
    blocked = check(np.vstack([cloud, post]), VacuumParams(max_planes=1))
    assert verdict_line(blocked) == "no vacuum: blocked"
    assert verdict_line(check(cloud)).startswith("vacuum, 8.")
    small = check(clean_object_cloud(_box_cloud(size=(0.03, 0.03, 0.03), spacing=0.001)).points)
    assert verdict_line(small).startswith("no vacuum: ") and "(-" in verdict_line(small)
    assert plot_decisions([("box", cloud, blocked)], tmp_path / "v.png").stat().st_size > 10_000


def test_bench_perception_prints_its_numbers_as_json(capsys):
    import json

    from gripsense.cli import main

    assert main(["bench", "perception", "--frames", "1", "--maskrcnn", "none", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()[-1]
    results = json.loads(out)
    for key in ("depth_segmenter_s", "ransac_adaptive_s", "outliers_s", "cloud_filter_s", "vacuum_box_s"):
        assert results[key] > 0
