"""Mask R-CNN through torchvision, as in the paper: build, load a checkpoint, predict masks.

Two architectures: "r50", torchvision's maskrcnn_resnet50_fpn (the paper's), and "light", a
MobileNetV3-Large FPN backbone tapped from stride 8 with slimmer box and mask heads, several
times faster on a CPU. Weights come from a local checkpoint written by `gripsense detector
train`; COCO / ImageNet weights are used only when asked for and downloadable.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripsense.errors import ConfigError, InputError

ARCHS = ("r50", "light")
DEFAULT_MIN_SIZE = {"r50": 480, "light": 320}
FPN_CHANNELS_LIGHT = 128


@dataclass
class Detection:
    label: str
    score: float
    box: np.ndarray      # x1, y1, x2, y2 pixels
    mask: np.ndarray     # (H, W) bool


def build_model(arch: str, num_classes: int, pretrained: str | None = None, min_size: int | None = None):
    """A Mask R-CNN with `num_classes` (background included) for 640x480-like images.

    pretrained: None (random init), "coco" (r50 only: torchvision's COCO weights, heads
    replaced) or "imagenet" (the backbone's ImageNet weights). Download failures raise ConfigError.
    """
    import torch
    from torchvision.models.detection import MaskRCNN, maskrcnn_resnet50_fpn
    from torchvision.models.detection.anchor_utils import AnchorGenerator
    from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
    from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor

    if arch not in ARCHS:
        raise ConfigError(f"detector architecture {arch!r} is unknown: choose one of {', '.join(ARCHS)}")
    if pretrained not in (None, "coco", "imagenet"):
        raise ConfigError(f"pretrained {pretrained!r} is unknown: use coco, imagenet or nothing")
    min_size = min_size or DEFAULT_MIN_SIZE[arch]
    max_size = int(round(min_size * 4 / 3))
    try:
        if arch == "r50":
            from torchvision.models import ResNet50_Weights
            from torchvision.models.detection import MaskRCNN_ResNet50_FPN_Weights

            if pretrained == "coco":
                model = maskrcnn_resnet50_fpn(weights=MaskRCNN_ResNet50_FPN_Weights.COCO_V1, min_size=min_size,
                                              max_size=max_size)
                # Transfer learning as in the paper: new box and mask predictors for our classes.
                model.roi_heads.box_predictor = FastRCNNPredictor(1024, num_classes)
                model.roi_heads.mask_predictor = MaskRCNNPredictor(256, 256, num_classes)
                return model
            return maskrcnn_resnet50_fpn(weights=None, num_classes=num_classes, min_size=min_size, max_size=max_size,
                                         weights_backbone=ResNet50_Weights.IMAGENET1K_V1 if pretrained else None)
        from torchvision.models import MobileNet_V3_Large_Weights, mobilenet_v3_large
        from torchvision.models.detection.backbone_utils import BackboneWithFPN
        from torchvision.models.detection.rpn import RPNHead
        from torchvision.ops.feature_pyramid_network import LastLevelMaxPool

        if pretrained == "coco":
            raise ConfigError("COCO weights exist only for the r50 detector: use --pretrained imagenet with light")
        weights = MobileNet_V3_Large_Weights.IMAGENET1K_V1 if pretrained else None
        # Frozen statistics only make sense for pretrained weights; from scratch they must learn.
        from torchvision.ops import misc as misc_nn_ops
        norm = misc_nn_ops.FrozenBatchNorm2d if pretrained else torch.nn.BatchNorm2d
        features = mobilenet_v3_large(weights=weights, norm_layer=norm).features
        # Stages end where the stride doubles; tap strides 8, 16, 32 (and the last block), so
        # that small objects (a ball is 40 px across at 320 px) still get fine features.
        stages = [0] + [i for i, b in enumerate(features) if getattr(b, "_is_cn", False)] + [len(features) - 1]
        taps = stages[2:]
        backbone = BackboneWithFPN(features, {f"{idx}": str(k) for k, idx in enumerate(taps)},
                                   [features[idx].out_channels for idx in taps], out_channels=FPN_CHANNELS_LIGHT,
                                   extra_blocks=LastLevelMaxPool())
        anchors = AnchorGenerator(((16,), (32,), (64,), (128,), (256,))[:len(taps) + 1], ((0.5, 1.0, 2.0),) * (len(taps) + 1))
        c = FPN_CHANNELS_LIGHT
        # Fewer proposals and sampled RoIs than the R50 defaults: the scenes hold 1-3 objects.
        return MaskRCNN(backbone, num_classes=None, rpn_anchor_generator=anchors, rpn_head=RPNHead(c, 3),
                        min_size=min_size, max_size=max_size,
                        rpn_pre_nms_top_n_train=1000, rpn_post_nms_top_n_train=500,
                        rpn_pre_nms_top_n_test=500, rpn_post_nms_top_n_test=200,
                        box_batch_size_per_image=128, box_detections_per_img=20,
                        box_head=TwoMLPHead(c * 7 * 7, 256), box_predictor=FastRCNNPredictor(256, num_classes),
                        mask_head=MaskRCNNHeads(c, (128, 128), 1), mask_predictor=MaskRCNNPredictor(128, 128, num_classes))
    except (OSError, RuntimeError, ValueError) as exc:   # urllib errors are OSErrors
        if pretrained:
            raise ConfigError(f"cannot download {pretrained} weights for {arch} ({type(exc).__name__}): train from "
                              "scratch (no --pretrained) or from a local checkpoint (--init FILE)") from None
        raise


class Detector:
    """A trained Mask R-CNN and its class names; `predict` takes an RGB uint8 image."""

    def __init__(self, model, classes: list[str], arch: str):
        self.model = model.eval()
        self.classes = list(classes)
        self.arch = arch

    def predict(self, color_rgb: np.ndarray, score_threshold: float = 0.5, mask_threshold: float = 0.5) -> list[Detection]:
        import torch

        img = np.asarray(color_rgb)
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise InputError(f"image has shape {img.shape} {img.dtype}: expected (H, W, 3) uint8 RGB")
        x = torch.from_numpy(img).permute(2, 0, 1).float().div_(255.0)
        with torch.inference_mode():
            out = self.model([x])[0]
        result = []
        for box, label, score, mask in zip(out["boxes"], out["labels"], out["scores"], out["masks"]):
            if float(score) < score_threshold:
                continue
            name = self.classes[int(label) - 1] if 0 < int(label) <= len(self.classes) else str(int(label))
            result.append(Detection(name, float(score), box.numpy(), (mask[0] > mask_threshold).numpy()))
        return result


def save_checkpoint(path: str | Path, model, arch: str, classes: list[str], min_size: int, **info) -> Path:
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": "gripsense-detector-1", "arch": arch, "classes": list(classes), "min_size": min_size,
                "state_dict": model.state_dict(), **info}, path)
    return path


def read_checkpoint(path: str | Path) -> dict:
    import torch

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"detector checkpoint {path} does not exist: train one with `gripsense detector train` "
                          "or unset GRIPSENSE_DETECTOR to use the depth segmenter")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many types for a bad file
        raise ConfigError(f"detector checkpoint {path} is unreadable ({type(exc).__name__}): retrain or re-copy it") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != "gripsense-detector-1":
        raise ConfigError(f"{path} is not a gripsense detector checkpoint: write one with `gripsense detector train`")
    return ckpt


def load_detector(path: str | Path) -> Detector:
    ckpt = read_checkpoint(path)
    model = build_model(ckpt["arch"], len(ckpt["classes"]) + 1, min_size=ckpt["min_size"])
    model.load_state_dict(ckpt["state_dict"])
    return Detector(model, ckpt["classes"], ckpt["arch"])
