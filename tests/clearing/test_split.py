"""Touching objects of one colour and height split at the necks of their outline, single objects never split."""

import numpy as np
import pytest

from gripsense.clearing.split import neck_split


def _disc(shape, centre, r):
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    return (yy - centre[0]) ** 2 + (xx - centre[1]) ** 2 <= r * r


def _iou(a, b):
    return (a & b).sum() / (a | b).sum()


def _matched(pieces, truth):
    return sorted(max(_iou(p, t) for p in pieces) for t in truth)


def test_two_cups_touching_rim_to_rim_are_two_objects_and_their_floors_go_with_them():
    shape = (160, 240)
    cups = [_disc(shape, (80, 70), 55), _disc(shape, (80, 178), 55)]     # rims touching (a pixel apart)
    mask = cups[0] | cups[1]
    heights = np.where(mask, 0.095, np.nan).astype(np.float32)
    for c in ((80, 70), (80, 178)):
        heights[_disc(shape, c, 30)] = 0.009                          # each cup's floor, seen inside its rim
    pieces = neck_split(mask, heights)
    assert len(pieces) == 2
    assert _matched(pieces, cups)[0] > 0.95


def test_three_cups_in_a_triangle_with_the_gap_between_them_are_three():
    shape = (240, 240)
    r = 50
    centres = [(70, 120), (70 + int(r * np.sqrt(3)) + 1, 120 - r - 1), (70 + int(r * np.sqrt(3)) + 1, 120 + r + 1)]
    cups = [_disc(shape, c, r) for c in centres]
    mask = cups[0] | cups[1] | cups[2]
    mask[100:130, 110:130] = True                       # the gap between them, filled by the depth segmenter
    heights = np.where(cups[0] | cups[1] | cups[2], 0.095, 0.0).astype(np.float32)
    pieces = neck_split(mask, heights)
    assert len(pieces) == 3
    assert _matched(pieces, cups)[0] > 0.9


@pytest.mark.parametrize("what", ["lying bottle", "box lit and shaded", "cup rim and inside", "crescent behind a ball"])
def test_one_object_is_never_split(what):
    shape = (200, 260)
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    heights = None
    if what == "lying bottle":                          # a body and a narrower neck and cap, along x
        mask = (np.abs(yy - 100) <= 32) & (xx >= 20) & (xx <= 180) | (np.abs(yy - 100) <= 14) & (xx > 180) & (xx <= 240)
        heights = np.where(mask, 0.064 - 0.0004 * np.abs(yy - 100), np.nan).astype(np.float32)
    elif what == "box lit and shaded":                  # its top and its side face: one convex outline
        mask = (yy >= 40) & (yy <= 160) & (xx >= 40) & (xx <= 220)
        heights = np.where(mask, np.where(xx < 180, 0.06, 0.06 - 0.0015 * (xx - 180)), np.nan).astype(np.float32)
    elif what == "cup rim and inside":
        mask = _disc(shape, (100, 130), 70)
        heights = np.where(mask, 0.095, np.nan).astype(np.float32)
        heights[_disc(shape, (100, 130), 45)] = 0.008
    else:                                               # a disc with a ball in front of it, off-centre
        mask = _disc(shape, (100, 130), 80) & ~_disc(shape, (100, 170), 60)
    assert len(neck_split(mask, heights)) == 1


def test_touching_paper_cups_of_one_colour_in_the_world_are_separated():
    """Three paper cups standing rim to rim, as the clearing loop first sees them: the old segmentation
    (colour edges only) gives one object, the shape split three."""
    from gripsense.clearing.choose import colour_masks
    from gripsense.clearing.scene import ClutterObject, ClutterScene
    from gripsense.clearing.segbench import score, view_of
    from gripsense.clearing.split import object_masks
    from gripsense.config.cell import load_cell
    from gripsense.objects import get_object
    cup = get_object("paper_cup")
    at = [(0.262, -0.0401), (0.262, 0.0401), (0.3313, 0.0)]           # 8.02 cm apart: rims 0.2 mm apart
    scene = ClutterScene(None, tuple(ClutterObject(i, cup, "upright", (x, y, 0.0), (1.0, 0.0, 0.0, 0.0))
                                     for i, (x, y) in enumerate(at)))
    frame, _, owner, _ = view_of(scene, load_cell(None), seed=0)
    assert score(colour_masks(frame), owner)["merged"] == 3
    assert score(object_masks(frame), owner)["correct"] == 3


def test_segbench_scores_each_object_correct_merged_split_or_missed():
    from gripsense.clearing.segbench import score
    owner = np.zeros((40, 100), np.int32)
    owner[5:35, 0:20], owner[5:35, 25:45], owner[5:35, 50:70], owner[5:35, 75:95] = 1, 2, 3, 4
    both = (owner == 1) | (owner == 2)                                     # 1 and 2 in one segment
    halves = [(owner == 3) & (np.arange(100) < 60), (owner == 3) & (np.arange(100) >= 60)]
    r = score([both] + halves + [owner == 4], owner)
    assert r["per_object"] == {1: "merged", 2: "merged", 3: "split", 4: "correct"}
    assert score([owner == 4], owner)["per_object"][1] == "missed"
    assert score([np.zeros_like(both) | (owner == 0)], owner)["extra"] == 1


def test_segbench_bad_seeds_say_one_line(capsys):
    from gripsense.clearing.segbench import main
    assert main(["--seeds", "a-b"]) == 2
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "--seeds" in out
