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


def _coco_like_weights(path):
    """A state dict shaped like torchvision's COCO maskrcnn_resnet50_fpn file (random values: no downloads here)."""
    import torch
    from torchvision.models.detection import maskrcnn_resnet50_fpn

    torch.manual_seed(0)
    torch.save(maskrcnn_resnet50_fpn(weights=None, weights_backbone=None).state_dict(), path)
    return path


def test_coco_weights_on_disk_start_the_r50_with_new_heads_and_frozen_norm(tmp_path):
    import torch
    from torchvision.ops.misc import FrozenBatchNorm2d

    from gripsense.perception.detector import build_model

    weights = _coco_like_weights(tmp_path / "maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth")
    model = build_model("r50", 3, weights_path=weights, min_size=64)
    state = torch.load(weights, weights_only=True)
    loaded = model.state_dict()
    # Backbone, FPN, RPN and the heads' shared layers are the file's; the predictors are new, for 3 classes.
    for key in ("backbone.body.conv1.weight", "backbone.fpn.inner_blocks.0.0.weight", "rpn.head.conv.0.0.weight",
                "roi_heads.box_head.fc6.weight", "roi_heads.mask_head.0.0.weight"):
        assert torch.equal(loaded[key], state[key])
    assert model.roi_heads.box_predictor.cls_score.out_features == 3
    assert model.roi_heads.mask_predictor.mask_fcn_logits.out_channels == 3
    assert isinstance(model.backbone.body.bn1, FrozenBatchNorm2d) and model.backbone.body.bn1.eps == 0.0
    assert not model.backbone.body.layer1[0].conv1.weight.requires_grad       # as torchvision trains from COCO
    assert model.backbone.body.layer4[0].conv1.weight.requires_grad


def test_bad_coco_weights_files_are_config_errors(tmp_path):
    import torch

    from gripsense.perception.detector import build_model

    with pytest.raises(ConfigError, match="does not exist"):
        build_model("r50", 3, weights_path=tmp_path / "none.pth")
    (tmp_path / "junk.pth").write_bytes(b"junk")
    with pytest.raises(ConfigError, match="unreadable"):
        build_model("r50", 3, weights_path=tmp_path / "junk.pth")
    torch.save({"conv.weight": torch.zeros(3, 3)}, tmp_path / "other.pth")
    with pytest.raises(ConfigError, match="not torchvision's maskrcnn_resnet50_fpn COCO weights"):
        build_model("r50", 3, weights_path=tmp_path / "other.pth")
    torch.save({"format": "gripsense-detector-1"}, tmp_path / "ours.pt")
    with pytest.raises(ConfigError, match="--init"):
        build_model("r50", 3, weights_path=tmp_path / "ours.pt")
    weights = _coco_like_weights(tmp_path / "coco.pth")
    with pytest.raises(ConfigError, match="only for the r50"):
        build_model("light", 3, weights_path=weights)
    with pytest.raises(ConfigError, match="give one of them"):
        build_model("r50", 3, pretrained="coco", weights_path=weights)


def _backbone_out(model, x):
    import torch

    with torch.inference_mode():
        return model.eval().backbone(x)


def test_a_fine_tuned_checkpoint_reloads_with_frozen_norm_and_the_same_outputs(tmp_path, capsys):
    import torch
    from torchvision.ops.misc import FrozenBatchNorm2d

    from gripsense.cli import main
    from gripsense.perception.detector import load_detector, read_checkpoint

    data = _tiny_dataset(tmp_path / "d")
    weights = _coco_like_weights(tmp_path / "coco.pth")
    ckpt = tmp_path / "r50.pt"
    assert main(["detector", "train", str(data), "--out", str(ckpt), "--arch", "r50", "--weights", str(weights),
                 "--steps", "1", "--min-size", "64", "--threads", "1", "--plot", str(tmp_path / "l.png")]) == 0
    capsys.readouterr()
    saved = read_checkpoint(ckpt)
    assert saved["norm"] == "frozen" and saved["norm_eps"] == 0.0
    det = load_detector(ckpt)
    norms = [m for m in det.model.backbone.modules() if isinstance(m, FrozenBatchNorm2d)]
    assert norms and not any(isinstance(m, torch.nn.BatchNorm2d) for m in det.model.modules())
    assert all(m.eps == 0.0 for m in norms)
    # The same network as trained: rebuild it the old way (BatchNorm2d, eps 1e-5) and it differs.
    from gripsense.perception.detector import build_model
    x = torch.rand(1, 3, 64, 80)
    ref = build_model("r50", 3, weights_path=weights, min_size=64)
    ref.load_state_dict(saved["state_dict"])
    got, want = _backbone_out(det.model, x), _backbone_out(ref, x)
    assert all(torch.equal(got[k], want[k]) for k in want)
    old_way = build_model("r50", 3, min_size=64)
    old_way.load_state_dict(saved["state_dict"], strict=False)
    assert not all(torch.equal(_backbone_out(old_way, x)[k], want[k]) for k in want)
    # Training on from it (--init) keeps the statistics frozen.
    stats = det.model.backbone.body.bn1.running_mean.clone()
    det.model.train()
    det.model.backbone(torch.rand(2, 3, 64, 80))
    assert torch.equal(det.model.backbone.body.bn1.running_mean, stats)


def test_checkpoints_without_a_norm_record_still_load_with_the_right_norm(tmp_path):
    import torch
    from torchvision.ops.misc import FrozenBatchNorm2d

    from gripsense.perception.detector import build_model, load_detector

    for pretrained_norm, layer in (("frozen", FrozenBatchNorm2d), ("batch", torch.nn.BatchNorm2d)):
        model = build_model("light", 3, min_size=64, norm=pretrained_norm)
        path = tmp_path / f"{pretrained_norm}.pt"
        torch.save({"format": "gripsense-detector-1", "arch": "light", "classes": ["a", "b"], "min_size": 64,
                    "state_dict": model.state_dict()}, path)            # as written before the record existed
        det = load_detector(path)
        first = next(m for m in det.model.backbone.modules() if isinstance(m, (FrozenBatchNorm2d, torch.nn.BatchNorm2d)))
        assert isinstance(first, layer)


def test_training_scenes_include_touching_objects_with_their_own_masks(tmp_path):
    from gripsense.perception.coco import segmentation_to_mask
    from gripsense.perception.synth_dataset import TOUCH_GAP_M, _scene, footprint_reach_m

    rng = np.random.default_rng(4)
    scenes = [_scene(rng) for _ in range(60)]
    touching = []
    for placements, _, _ in scenes:
        if len(placements) < 2:
            continue
        a, b = placements[0], placements[1]
        d = np.hypot(b.x_m - a.x_m, b.y_m - a.y_m)
        direction = np.arctan2(b.y_m - a.y_m, b.x_m - a.x_m)
        gap = d - footprint_reach_m(a, direction) - footprint_reach_m(b, direction + np.pi)
        if gap <= TOUCH_GAP_M[1] + 1e-9:
            touching.append(gap)
    assert 8 <= len(touching) <= 30 and min(touching) >= -1e-9
    # Rendered: each touching object has its own mask, and the masks do not overlap.
    from gripsense.perception.synth_dataset import write_dataset
    folder = write_dataset(tmp_path / "ds", 12, seed=4, split="train", save_depth=False)
    data = CocoInstances(folder)
    seen = 0
    for i in range(len(data)):
        anns = data._anns[data.images[i]["id"]]
        masks = [segmentation_to_mask(a["segmentation"], 480, 640) for a in anns]
        for j in range(len(masks)):
            for k in range(j + 1, len(masks)):
                overlap = (masks[j] & masks[k]).sum() / min(masks[j].sum(), masks[k].sum())
                assert overlap < 0.02
                if (np.roll(masks[j], 3, axis=0) & masks[k]).any() or (np.roll(masks[j], 3, axis=1) & masks[k]).any():
                    seen += 1
    assert seen >= 1        # some pairs of masks meet within a few pixels
