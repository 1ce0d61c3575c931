"""Fine-tune or train Mask R-CNN on a COCO-format dataset, with progress, a loss plot and mask IoU.

The paper fine-tuned from COCO weights on 200 images. Where nothing can be downloaded (as
here) training starts from scratch or from a local checkpoint; a time limit keeps runs
within what a CPU allows. Every random choice (batches, flips, initialisation) is seeded.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from gripsense.errors import ConfigError, InputError
from gripsense.perception.coco import CocoInstances
from gripsense.perception.detector import (DEFAULT_MIN_SIZE, Detector, build_model, checkpoint_norm, read_checkpoint,
                                           save_checkpoint)


@dataclass(frozen=True)
class TrainConfig:
    arch: str = "light"
    steps: int = 400
    batch_size: int = 2
    lr: float = 3e-4            # AdamW; from scratch it is steadier than SGD at batch 2
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    seed: int = 0
    pretrained: str | None = None
    weights: str | None = None  # torchvision's COCO weights file on disk (r50), used as pretrained="coco" would be
    init: str | None = None     # a gripsense checkpoint to start from
    min_size: int | None = None
    max_minutes: float | None = None
    log_every: int = 10
    threads: int | None = None  # torch intra-op threads; 1 is fastest on a small shared CPU (no spin contention)

    def __post_init__(self):
        if self.steps < 1 or self.batch_size < 1:
            raise ConfigError(f"training steps {self.steps} and batch size {self.batch_size} must be at least 1")
        if not self.lr > 0:
            raise ConfigError(f"learning rate {self.lr} must be positive")
        if self.weights is not None and self.init is not None:
            raise ConfigError(f"--weights {self.weights} and --init {self.init} both give starting weights: give one")


def _to_tensors(image: np.ndarray, target: dict, flip: bool):
    import torch

    if flip:
        w = image.shape[1]
        image = image[:, ::-1]
        boxes = target["boxes"].copy()
        boxes[:, [0, 2]] = w - target["boxes"][:, [2, 0]]
        target = {"boxes": boxes, "labels": target["labels"], "masks": target["masks"][:, :, ::-1]}
    x = torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1).float().div_(255.0)
    t = {"boxes": torch.from_numpy(target["boxes"]), "labels": torch.from_numpy(target["labels"]),
         "masks": torch.from_numpy(np.ascontiguousarray(target["masks"]))}
    return x, t


def train(dataset: str | Path, out: str | Path, config: TrainConfig = TrainConfig(),
          progress: Callable[[str], None] = print) -> dict:
    """Train on `dataset` (a COCO folder or .json) and write the checkpoint to `out`; returns the history."""
    import torch

    data = CocoInstances(dataset)
    if config.threads:
        torch.set_num_threads(config.threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    min_size = config.min_size or DEFAULT_MIN_SIZE[config.arch]
    if config.init:
        ckpt = read_checkpoint(config.init)
        if ckpt["arch"] != config.arch or ckpt["classes"] != data.classes:
            raise ConfigError(f"checkpoint {config.init} is a {ckpt['arch']} for {ckpt['classes']}: it must match "
                              f"--arch {config.arch} and the dataset's classes {data.classes}")
        # Go on with the normalisation it was trained with (frozen statistics stay frozen).
        norm, eps = checkpoint_norm(ckpt)
        model = build_model(config.arch, len(data.classes) + 1, min_size=min_size, norm=norm, norm_eps=eps)
        model.load_state_dict(ckpt["state_dict"])
    else:
        model = build_model(config.arch, len(data.classes) + 1, config.pretrained, min_size, weights_path=config.weights)
    model.train()
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)

    def lr_at(step: int) -> float:
        warm = min(1.0, (step + 1) / max(1, config.warmup_steps))
        return config.lr * warm * 0.5 * (1 + math.cos(math.pi * step / config.steps))

    history: dict[str, list[float]] = {"step": [], "loss": []}
    start = time.perf_counter()
    order = rng.permutation(len(data))
    cursor = 0
    steps_done = 0
    for step in range(config.steps):
        images, targets = [], []
        for _ in range(config.batch_size):
            if cursor >= len(order):
                order, cursor = rng.permutation(len(data)), 0
            image, target = data.load(int(order[cursor]))
            cursor += 1
            if len(target["labels"]) == 0:
                continue
            x, t = _to_tensors(image, target, flip=bool(rng.random() < 0.5))
            images.append(x)
            targets.append(t)
        if not images:
            continue
        for g in opt.param_groups:
            g["lr"] = lr_at(step)
        losses = model(images, targets)
        loss = sum(losses.values())
        if not torch.isfinite(loss):
            raise InputError(f"training diverged at step {step + 1} (loss {float(loss)}): lower --lr")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, 10.0)
        opt.step()
        steps_done = step + 1
        history["step"].append(steps_done)
        history["loss"].append(float(loss.detach()))
        for k, v in losses.items():
            history.setdefault(k, []).append(float(v.detach()))
        elapsed = time.perf_counter() - start
        if steps_done % config.log_every == 0 or steps_done == config.steps:
            recent = np.mean(history["loss"][-config.log_every:])
            eta = elapsed / steps_done * (config.steps - steps_done)
            progress(f"step {steps_done}/{config.steps}  loss {recent:.3f}  mask {history['loss_mask'][-1]:.3f}  "
                     f"{elapsed / steps_done:.2f} s/step  eta {eta / 60:.1f} min")
        if config.max_minutes is not None and elapsed > config.max_minutes * 60:
            progress(f"time limit of {config.max_minutes} min reached after {steps_done} steps")
            break
    save_checkpoint(out, model, config.arch, data.classes, min_size, trained_steps=steps_done,
                    config=asdict(config), loss=history["loss"][-config.log_every:])
    history["seconds"] = [time.perf_counter() - start]
    return history


def plot_losses(history: dict, path: str | Path) -> Path:
    """A PNG of the total and per-part training losses against the step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    steps = history["step"]
    for key, values in history.items():
        if key in ("step", "seconds") or len(values) != len(steps):
            continue
        k = max(1, len(values) // 50)
        smooth = np.convolve(values, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1:], smooth, label=key, lw=2 if key == "loss" else 1)
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    ax.set_title("Mask R-CNN training")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


def evaluate(detector: Detector, dataset: str | Path, score_threshold: float = 0.5, limit: int | None = None,
             progress: Callable[[int, int], None] | None = None) -> dict:
    """Mask IoU on held-out images: for every ground-truth instance, the best IoU of a detection of its class.

    Missed instances count 0. Also: recall at IoU 0.5, the IoU ignoring the class (how well
    the object is cut out, whatever it was called), and the mean IoU of the target object
    alone (the one the camera looked at), comparable with the depth segmenter.
    """
    data = CocoInstances(dataset)
    n = len(data) if limit is None else min(limit, len(data))
    ious, any_ious, target_ious = [], [], []
    seconds = 0.0
    for i in range(n):
        image, target = data.load(i)
        t0 = time.perf_counter()
        dets = detector.predict(image, score_threshold)
        seconds += time.perf_counter() - t0
        anns = data._anns[data.images[i]["id"]]
        for label, gt, ann in zip(target["labels"], target["masks"].astype(bool), anns):
            name = data.classes[int(label) - 1]
            best = max((mask_iou(d.mask, gt) for d in dets if d.label == name), default=0.0)
            ious.append(best)
            any_ious.append(max((mask_iou(d.mask, gt) for d in dets), default=0.0))
            if ann.get("target"):
                target_ious.append(best)
        if progress:
            progress(i + 1, n)
    ious_arr = np.asarray(ious)
    return {"images": n, "instances": len(ious), "mask_iou": float(ious_arr.mean()) if len(ious) else 0.0,
            "recall_at_0.5": float((ious_arr >= 0.5).mean()) if len(ious) else 0.0,
            "mask_iou_any_class": float(np.mean(any_ious)) if any_ious else 0.0,
            "target_mask_iou": float(np.mean(target_ious)) if target_ious else None,
            "seconds_per_image": seconds / max(1, n)}


def evaluate_depth_segmenter(dataset: str | Path, limit: int | None = None) -> dict:
    """Mask IoU of the training-free depth segmenter on the target object of each held-out image.

    Needs the dataset's depth PNGs (depth/NNNNNN.png, millimetres) and intrinsics.json, as
    written by `gripsense dataset synth-detection`.
    """
    import json

    import cv2

    from gripsense.camera.frame import Frame, Intrinsics
    from gripsense.perception.depth_segment import depth_segment

    data = CocoInstances(dataset)
    intr_file = data.root / "intrinsics.json"
    if not intr_file.is_file():
        raise InputError(f"{intr_file} is missing: the depth segmenter needs the dataset's camera intrinsics")
    intr = Intrinsics.from_dict(json.loads(intr_file.read_text()))
    n = len(data) if limit is None else min(limit, len(data))
    ious, seconds = [], 0.0
    for i in range(n):
        image, target = data.load(i)
        stem = Path(data.images[i]["file_name"]).stem
        depth = cv2.imread(str(data.root / "depth" / f"{stem}.png"), cv2.IMREAD_UNCHANGED)
        if depth is None:
            raise InputError(f"depth image depth/{stem}.png is missing: render the dataset with depth")
        frame = Frame(image, depth.astype(np.float32) / 1000.0, intr)
        t0 = time.perf_counter()
        mask = depth_segment(frame)
        seconds += time.perf_counter() - t0
        anns = data._anns[data.images[i]["id"]]
        for gt, ann in zip(target["masks"].astype(bool), anns):
            if ann.get("target"):
                ious.append(mask_iou(mask, gt))
    return {"images": n, "target_mask_iou": float(np.mean(ious)) if ious else None,
            "seconds_per_image": seconds / max(1, n)}
