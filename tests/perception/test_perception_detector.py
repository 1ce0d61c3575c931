"""Mask R-CNN plumbing on tiny data: COCO masks, a two-step training run, checkpoints, prediction."""

import json

import numpy as np
import pytest

from gripsense.errors import ConfigError, InputError
from gripsense.perception.coco import CocoInstances, mask_to_polygons, polygons_to_mask, segmentation_to_mask, write_coco


def _tiny_dataset(folder, n=2, h=96, w=128):
    import cv2

    (folder / "images").mkdir(parents=True)
    rng = np.random.default_rng(0)
    images, anns = [], []
    for i in range(n):
        img = np.full((h, w, 3), 120, np.uint8)
        x, y = int(rng.integers(10, 60)), int(rng.integers(10, 40))
        img[y:y + 30, x:x + 40] = (200, 60, 40)
        mask = np.zeros((h, w), bool)
        mask[y:y + 30, x:x + 40] = True
        cv2.imwrite(str(folder / f"images/{i}.png"), img[..., ::-1])
        images.append({"id": i + 1, "file_name": f"images/{i}.png", "width": w, "height": h})
        anns.append({"id": i + 1, "image_id": i + 1, "category_id": 1, "segmentation": mask_to_polygons(mask),
                     "area": int(mask.sum()), "iscrowd": 0, "bbox": [x, y, 40, 30], "target": True})
    write_coco(folder / "annotations.json", images, anns, ["box", "ball"])
    return folder


def test_polygons_and_rle_decode_to_the_mask():
    mask = np.zeros((20, 30), bool)
    mask[5:12, 8:20] = True
    assert np.array_equal(polygons_to_mask(mask_to_polygons(mask), 20, 30), mask)
    # Uncompressed RLE, column-major: 2 zeros, 3 ones, the rest zeros, in a 5x2 image.
    rle = {"counts": [2, 3, 5], "size": [5, 2]}
    assert segmentation_to_mask(rle, 5, 2)[:, 0].tolist() == [False, False, True, True, True]
    with pytest.raises(InputError, match="compressed RLE"):
        segmentation_to_mask({"counts": "abc", "size": [5, 2]}, 5, 2)


def test_dataset_loads_boxes_labels_masks(tmp_path):
    data = CocoInstances(_tiny_dataset(tmp_path / "d"))
    img, target = data.load(0)
    assert img.shape == (96, 128, 3) and data.classes == ["box", "ball"]
    assert target["labels"].tolist() == [1]
    x1, y1, x2, y2 = target["boxes"][0]
    assert (x2 - x1, y2 - y1) == (40, 30) and target["masks"][0].sum() == 1200
    with pytest.raises(InputError, match="do not exist"):
        CocoInstances(tmp_path / "missing")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(InputError, match="malformed"):
        CocoInstances(tmp_path / "bad.json")


def test_two_training_steps_write_a_checkpoint_that_predicts_and_segments(tmp_path, monkeypatch):
    from gripsense.camera import Frame, Intrinsics
    from gripsense.perception.detector import load_detector
    from gripsense.perception.segment import segment
    from gripsense.perception.train_detector import TrainConfig, evaluate, plot_losses, train

    data = _tiny_dataset(tmp_path / "d")
    ckpt = tmp_path / "light.pt"
    history = train(data, ckpt, TrainConfig(arch="light", steps=2, min_size=96, log_every=1, threads=1), progress=lambda s: None)
    assert len(history["loss"]) == 2 and all(np.isfinite(history["loss"]))
    assert {"loss_mask", "loss_classifier", "loss_objectness"} <= set(history)
    assert plot_losses(history, tmp_path / "loss.png").stat().st_size > 1000
    det = load_detector(ckpt)
    assert det.classes == ["box", "ball"] and det.arch == "light"
    img, _ = CocoInstances(data).load(0)
    dets = det.predict(img, score_threshold=0.0)
    for d in dets:
        assert d.mask.shape == (96, 128) and d.mask.dtype == bool and d.label in det.classes
    result = evaluate(det, data, score_threshold=0.0)
    assert result["images"] == 2 and result["instances"] == 2 and 0.0 <= result["mask_iou"] <= 1.0
    # segment() uses Mask R-CNN when a checkpoint is configured (here through the environment).
    monkeypatch.setenv("GRIPSENSE_DETECTOR", str(ckpt))
    frame = Frame(img, np.full((96, 128), 0.4, np.float32), Intrinsics(128, 96, 100.0, 100.0, 63.5, 47.5))
    mask = segment(frame, target="box")
    assert mask.shape == (96, 128) and mask.dtype == bool


def test_r50_builds_without_weights_and_runs_a_tiny_forward():
    import torch

    from gripsense.perception.detector import build_model

    model = build_model("r50", 3, min_size=64).eval()
    with torch.inference_mode():
        out = model([torch.rand(3, 64, 80)])[0]
    assert set(out) >= {"boxes", "labels", "scores", "masks"}


def test_bad_checkpoints_and_settings_are_config_errors(tmp_path):
    from gripsense.perception.detector import build_model, load_detector

    with pytest.raises(ConfigError, match="does not exist"):
        load_detector(tmp_path / "none.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ConfigError, match="unreadable"):
        load_detector(tmp_path / "junk.pt")
    with pytest.raises(ConfigError, match="unknown"):
        build_model("vgg", 3)
    with pytest.raises(ConfigError, match="only for the r50"):
        build_model("light", 3, pretrained="coco")


def test_synthetic_dataset_is_reproducible_and_readable(tmp_path):
    from gripsense.perception.synth_dataset import write_dataset

    a = write_dataset(tmp_path / "a", 2, seed=3, split="val")
    b = write_dataset(tmp_path / "b", 2, seed=3, split="val")
    assert json.loads((a / "annotations.json").read_text()) == json.loads((b / "annotations.json").read_text())
    data = CocoInstances(a)
    img, target = data.load(1)
    assert img.shape == (480, 640, 3) and len(target["labels"]) >= 1
    assert (a / "depth" / "000000.png").is_file()
    from gripsense.perception.train_detector import evaluate_depth_segmenter
    result = evaluate_depth_segmenter(a)
    assert result["images"] == 2 and result["target_mask_iou"] > 0.85
