"""CLI: synthetic detection datasets, Mask R-CNN training, prediction and evaluation."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gripsense.errors import InputError


def _progress_bar(label: str):
    def show(done: int, total: int) -> None:
        if done == total or done % max(1, total // 20) == 0:
            print(f"{label}: {done}/{total}", file=sys.stderr, flush=True)
    return show


def _setup_synth(p: argparse.ArgumentParser) -> None:
    p.add_argument("out", help="folder to write (OUT/train and OUT/val, COCO format)")
    p.add_argument("--images", type=int, default=200, help="training images (the paper used 200)")
    p.add_argument("--val", type=int, default=40, help="held-out images")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-depth", action="store_true", help="skip the 16-bit depth PNGs")


def _run_synth(args) -> int:
    from gripsense.perception.synth_dataset import write_dataset

    for split, count in (("train", args.images), ("val", args.val)):
        if count > 0:
            folder = write_dataset(args.out, count, args.seed, split, _progress_bar(split), not args.no_depth)
            print(f"{folder}: {count} images, annotations.json")
    return 0


def _setup_train(p: argparse.ArgumentParser) -> None:
    p.add_argument("dataset", help="COCO folder (with annotations.json) or .json file")
    p.add_argument("--out", required=True, help="checkpoint file to write")
    p.add_argument("--arch", choices=("light", "r50"), default="light")
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--batch-size", type=int, default=2)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--pretrained", choices=("coco", "imagenet"),
                   help="start from torchvision's downloadable weights (needs the internet)")
    p.add_argument("--weights", metavar="PATH",
                   help="r50: start from torchvision's COCO weights on disk (maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth), "
                        "heads replaced for our classes as with --pretrained coco")
    p.add_argument("--init", help="start from a gripsense checkpoint (same arch and classes)")
    p.add_argument("--min-size", type=int, help="shorter image side fed to the network (light 320, r50 480)")
    p.add_argument("--max-minutes", type=float, help="stop after this long and save")
    p.add_argument("--threads", type=int, help="torch CPU threads (1 is fastest on a small shared machine)")
    p.add_argument("--plot", help="loss plot PNG (default: beside the checkpoint)")
    p.add_argument("--eval", help="COCO folder to report mask IoU on after training")


def _run_train(args) -> int:
    from gripsense.perception.detector import load_detector
    from gripsense.perception.train_detector import TrainConfig, evaluate, plot_losses, train

    config = TrainConfig(arch=args.arch, steps=args.steps, batch_size=args.batch_size, lr=args.lr, seed=args.seed,
                         pretrained=args.pretrained, weights=args.weights, init=args.init, min_size=args.min_size,
                         max_minutes=args.max_minutes, threads=args.threads, warmup_steps=min(50, args.steps // 4 + 1),
                         log_every=max(1, min(10, args.steps // 10)))
    history = train(args.dataset, args.out, config, progress=lambda line: print(line, file=sys.stderr, flush=True))
    plot = plot_losses(history, args.plot or Path(args.out).with_suffix(".loss.png"))
    print(f"{args.out}: {len(history['step'])} steps in {history['seconds'][0] / 60:.1f} min; loss plot {plot}")
    if args.eval:
        result = evaluate(load_detector(args.out), args.eval, progress=_progress_bar("eval"))
        print(json.dumps(result))
    return 0


def _setup_predict(p: argparse.ArgumentParser) -> None:
    p.add_argument("image", help="RGB image (PNG/JPEG) or a saved frame (.npz)")
    p.add_argument("--checkpoint", help="checkpoint (default $GRIPSENSE_DETECTOR)")
    p.add_argument("--out", help="overlay image to write (default IMAGE.mask.png)")
    p.add_argument("--score", type=float, default=0.5, help="minimum detection score")


def _run_predict(args) -> int:
    import cv2
    import numpy as np

    from gripsense.errors import ConfigError
    from gripsense.perception.detector import load_detector
    from gripsense.perception.segment import configured_checkpoint

    ckpt = configured_checkpoint(args.checkpoint)
    if ckpt is None:
        raise ConfigError("no detector checkpoint: pass --checkpoint FILE or set GRIPSENSE_DETECTOR")
    detector = load_detector(ckpt)
    path = Path(args.image)
    if path.suffix == ".npz":
        from gripsense.camera import load_frame

        rgb = load_frame(path).color_rgb
    else:
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise InputError(f"image {path} is missing or unreadable: give a PNG or JPEG")
        rgb = bgr[..., ::-1].copy()
    dets = detector.predict(rgb, args.score)
    overlay = rgb.astype(float)
    colours = np.array([[230, 60, 60], [60, 200, 60], [60, 90, 230], [230, 180, 40], [180, 60, 220]], float)
    for i, d in enumerate(dets):
        overlay[d.mask] = 0.45 * overlay[d.mask] + 0.55 * colours[i % len(colours)]
    out_img = overlay.astype(np.uint8)[..., ::-1].copy()
    for d in dets:
        x1, y1, x2, y2 = (int(v) for v in d.box)
        cv2.rectangle(out_img, (x1, y1), (x2, y2), (255, 255, 255), 1)
        cv2.putText(out_img, f"{d.label} {d.score:.2f}", (x1, max(10, y1 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1)
    out = Path(args.out) if args.out else path.with_suffix(".mask.png")
    cv2.imwrite(str(out), out_img)
    for d in dets:
        print(f"{d.label}: score {d.score:.3f}, {int(d.mask.sum())} px, box {[round(float(v)) for v in d.box]}")
    print(f"{len(dets)} detection(s); overlay written to {out}")
    return 0


def _setup_eval(p: argparse.ArgumentParser) -> None:
    p.add_argument("dataset", help="COCO folder with held-out images")
    p.add_argument("--checkpoint", help="checkpoint (default $GRIPSENSE_DETECTOR)")
    p.add_argument("--score", type=float, default=0.5)
    p.add_argument("--limit", type=int, help="evaluate only the first N images")
    p.add_argument("--depth-segmenter", action="store_true",
                   help="evaluate the training-free depth segmenter on the target objects instead")


def _run_eval(args) -> int:
    from gripsense.errors import ConfigError
    from gripsense.perception.detector import load_detector
    from gripsense.perception.segment import configured_checkpoint
    from gripsense.perception.train_detector import evaluate, evaluate_depth_segmenter

    if args.depth_segmenter:
        print(json.dumps(evaluate_depth_segmenter(args.dataset, args.limit)))
        return 0
    ckpt = configured_checkpoint(args.checkpoint)
    if ckpt is None:
        raise ConfigError("no detector checkpoint: pass --checkpoint FILE or set GRIPSENSE_DETECTOR")
    print(json.dumps(evaluate(load_detector(ckpt), args.dataset, args.score, args.limit, _progress_bar("eval"))))
    return 0


def register(commands) -> None:
    commands.add("dataset synth-detection", "render a COCO instance-mask dataset of the five objects",
                 _run_synth, _setup_synth)
    commands.add("detector train", "train or fine-tune Mask R-CNN on a COCO dataset (progress, loss plot)",
                 _run_train, _setup_train)
    commands.add("detector predict", "run Mask R-CNN on an image and write the mask overlay", _run_predict, _setup_predict)
    commands.add("detector eval", "mask IoU of a checkpoint on held-out COCO images", _run_eval, _setup_eval)
