"""The grasp height under a narrow top (issue 12): the pads go past a bottle's neck and shoulder to
its body, within the fingers' reach, and objects without a neck keep the height they had; under a
rim wider than the body (a paper cup's lip) the pads go up to meet it.

Clouds come as the pick gets them: the product's synthetic camera, then `perceive` (segmenter,
cloud filter) and the shipped grasp model."""

from functools import lru_cache

import numpy as np
import pytest

from gripsense.camera.synthetic import scene_camera
from gripsense.grasp.annotate import GRASP_DEPTH_M
from gripsense.grasp.fit import JawGeometry
from gripsense.grasp.predict import predict_grasp
from gripsense.objects import get_object
from gripsense.pipeline.perceive import perceive

PAD_HALF_M = JawGeometry().pad_height_m / 2
BODY_TOP_M = 0.145          # the catalogue bottle's body ends here (camera.shapes: 21 cm less 2.5 cm neck, 4 cm shoulder)

# The TCP height (m) the rule gave before the shoulder rule, measured on these clouds at commit
# df77d4f (the tip of main this branch starts from): min(35 mm, half the depth) below the top.
BEFORE_M = {("box", 0.0): 0.0302, ("box", 0.2): 0.0305, ("ball", 0.0): 0.0340, ("ball", 0.2): 0.0342,
            ("paper_cup", 0.0): 0.0601, ("paper_cup", 0.2): 0.0604,
            ("wooden_block", 0.0): 0.0661, ("wooden_block", 0.2): 0.0658}
OLD_RULE_JAW = JawGeometry(palm_above_tcp_m=GRASP_DEPTH_M + 0.010, palm_clearance_m=0.010)   # reach = 35 mm: today's rule


@lru_cache(maxsize=None)
def _cloud(name: str, seed: int, tilt: float):
    f = scene_camera(name, seed=seed, tilt_rad=tilt).capture()
    p = perceive(f, f.truth.T_base_camera, {})
    return p


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("tilt", [0.0, 0.2])
def test_the_bottle_is_gripped_on_its_body_below_the_shoulder(seed, tilt):
    p = _cloud("bottle", seed, tilt)
    assert p.tool == "parallel"
    z = p.grasp.position_m[2]
    top = get_object("bottle").height_m
    assert z + PAD_HALF_M < BODY_TOP_M                     # the pads' upper edge is on the body, off the cone
    assert z >= 0.5 * top - 0.002                          # the TCP no lower than the middle (the table rule)
    assert z - PAD_HALF_M > 0.0
    assert top - z <= JawGeometry().max_depth_m            # the palm stays above the cap
    assert "below_shoulder" in p.grasp_info["adjustments"]
    # Before, the pads met the cone: the TCP 35 mm below the cap.
    old = predict_grasp(p.cloud, jaw=OLD_RULE_JAW)
    assert old.position_m[2] == pytest.approx(top - GRASP_DEPTH_M, abs=0.003) and "below_shoulder" not in old.adjustments


@pytest.mark.parametrize("name,seed,tilt", [(n, 1, t) for n in ("box", "ball", "wooden_block")
                                            for t in (0.0, 0.2)])
def test_objects_without_a_neck_keep_their_grasp_height(name, seed, tilt):
    cloud = _cloud(name, seed, tilt).cloud
    g = predict_grasp(cloud)
    assert "below_shoulder" not in g.adjustments and "under_rim" not in g.adjustments
    assert g.position_m[2] == pytest.approx(BEFORE_M[(name, tilt)], abs=0.003)
    assert g.position_m[2] == pytest.approx(predict_grasp(cloud, jaw=OLD_RULE_JAW).position_m[2], abs=0.003)


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("tilt", [0.0, 0.2])
def test_the_cups_rim_is_on_the_pads_not_on_the_fingers(seed, tilt):
    # The paper cup flares 13 mm in radius over its 95 mm and ends in a 2.5 mm rolled lip; pads
    # under the rim (the old rule: TCP at 60 mm, pads' top at 82 mm) leave the lip to the finger
    # above them, 2 mm behind the pad's face, which stops on it before the pads touch the wall.
    cloud = _cloud("paper_cup", seed, tilt).cloud
    g = predict_grasp(cloud)
    rim = get_object("paper_cup").height_m
    assert "under_rim" in g.adjustments and "below_shoulder" not in g.adjustments
    pads_top = g.position_m[2] + PAD_HALF_M
    assert rim <= pads_top <= rim + 0.006        # the whole lip (2.5 mm) on the pads, the top no more than 6 mm over
    assert g.position_m[2] > BEFORE_M[("paper_cup", tilt)] + 0.008
    assert g.position_m[2] - PAD_HALF_M > 0.0


@pytest.mark.parametrize("tilt", [0.0, 0.2])
def test_stray_points_do_not_move_the_bottle_grasp(tilt):
    cloud = _cloud("bottle", 4, tilt).cloud
    rng = np.random.default_rng(7)
    n = max(1, int(round(0.003 * len(cloud))))
    lo, hi = cloud.min(axis=0) - [0.03, 0.03, 0.0], cloud.max(axis=0) + [0.03, 0.03, 0.01]
    stray = rng.uniform(lo, hi, size=(n, 3))
    clean, noisy = predict_grasp(cloud), predict_grasp(np.vstack([cloud, stray]))
    assert "below_shoulder" in clean.adjustments and "below_shoulder" in noisy.adjustments
    assert np.linalg.norm(noisy.position_m - clean.position_m) <= 0.003


def test_the_fingers_reach_caps_the_depth():
    # A palm 70 mm above the TCP (10 mm clearance) lets the TCP 60 mm under the cap, short of the body.
    cloud = _cloud("bottle", 1, 0.0).cloud
    short = JawGeometry(palm_above_tcp_m=0.070, palm_clearance_m=0.010)
    g = predict_grasp(cloud, jaw=short)
    top = float(np.percentile(cloud[:, 2], 99.5))
    assert g.position_m[2] == pytest.approx(top - short.max_depth_m, abs=0.002)
    assert "below_shoulder" in g.adjustments


def test_a_palm_below_its_clearance_is_refused():
    from gripsense.errors import ConfigError

    with pytest.raises(ConfigError, match="palm"):
        JawGeometry(palm_above_tcp_m=0.01, palm_clearance_m=0.01)
