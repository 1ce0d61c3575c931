"""The target's mask in a frame: Mask R-CNN when a checkpoint is configured, else the depth segmenter.

The checkpoint comes from the `checkpoint` argument or the GRIPSENSE_DETECTOR environment
variable (a file written by `gripsense detector train`). `segment_target` also returns every
instance it found and whether the target is cut by the image edge (then part of it is out of
view and the pick moves the camera over it before deciding: `pipeline.recapture`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from gripsense.camera.frame import Frame
from gripsense.perception.depth_segment import DepthSegmentParams, depth_instances

CHECKPOINT_ENV = "GRIPSENSE_DETECTOR"
EDGE_MARGIN_PX = 1        # a mask pixel this close to the image border touches it
EDGE_MIN_PX = 3           # fewer touching pixels than this is a corner grazing the border, not a cut


@dataclass
class TargetMask:
    """The target and everything else found in one frame."""

    mask: np.ndarray          # (H,W) bool: the target
    cut_by_edge: bool         # the target runs out of view: it touches the image border (or no-depth at it)
    instances: np.ndarray     # (H,W) int32: 0 nothing, k > 0 instance k
    target_label: int         # the target's instance (0: no target, the mask is empty)


@dataclass
class EdgeContact:
    """Where a mask runs out of view: its pixels on the image border, or on the border of the
    valid depth where a strip without depth runs in from the image's left edge (the D435i's
    left strip, where only one imager sees)."""

    pixels: np.ndarray        # (N,2) rows of (u, v): mask pixels at the cut

    @property
    def cut(self) -> bool:
        return len(self.pixels) >= EDGE_MIN_PX


def _run_from_edge(no_depth: np.ndarray) -> np.ndarray:
    """Per row, how many pixels from the left edge have no depth before the first with depth."""
    first_valid = np.argmax(~no_depth, axis=1)
    return np.where(no_depth.all(axis=1), no_depth.shape[1], first_valid)


def edge_contact(mask: np.ndarray, depth_m: np.ndarray | None = None) -> EdgeContact:
    """The mask's pixels within EDGE_MARGIN_PX of where the image ends, or of where the valid
    depth that reaches in from its left edge along the row ends. A shadow without depth beside
    the object is no edge: it does not run in from the left border along the object's row. Only
    the left: the D435i's depth is referenced to its left imager, so its band without depth lies
    at the left edge; elsewhere a run without depth from the border is a shadow or a surface seen
    edge-on that happens to reach it (a tall bottle's stereo shadow running to the bottom edge)."""
    mask = np.asarray(mask, dtype=bool)
    h, w = mask.shape
    no_depth = np.zeros(mask.shape, bool) if depth_m is None else ~(np.isfinite(depth_m) & (depth_m > 0))
    cut = np.zeros_like(mask)
    # (view of the image turned so that the edge is on the left, how to turn the result back)
    for k, (view, back) in enumerate(((lambda a: a, lambda a: a), (lambda a: a[:, ::-1], lambda a: a[:, ::-1]),
                                      (lambda a: a.T, lambda a: a.T), (lambda a: a.T[:, ::-1], lambda a: a[:, ::-1].T))):
        run = _run_from_edge(view(no_depth)) if k == 0 else np.zeros(view(mask).shape[0], dtype=int)
        cols = np.arange(view(mask).shape[1])[None, :]
        cut |= back(view(mask) & (cols < run[:, None] + EDGE_MARGIN_PX))
    v, u = np.nonzero(cut)
    return EdgeContact(np.stack([u, v], axis=1))


@lru_cache(maxsize=2)
def _detector(path: str):
    from gripsense.perception.detector import load_detector

    return load_detector(path)


def configured_checkpoint(checkpoint: str | Path | None = None) -> str | None:
    """The checkpoint to use: the argument, else $GRIPSENSE_DETECTOR, else None (depth segmenter)."""
    value = checkpoint if checkpoint is not None else os.environ.get(CHECKPOINT_ENV)
    return str(value) if value else None


def _nearest_centre(masks: list[np.ndarray]) -> int:
    """Index of the mask whose centroid is nearest the image centre."""
    h, w = masks[0].shape
    best, best_dist = 0, np.inf
    for i, m in enumerate(masks):
        v, u = np.nonzero(m)
        if len(v) == 0:
            continue
        dist = np.hypot(u.mean() - (w - 1) / 2, v.mean() - (h - 1) / 2)
        if dist < best_dist:
            best, best_dist = i, dist
    return best


def segment_target(frame: Frame, checkpoint: str | Path | None = None, target: str | None = None,
                   score_threshold: float = 0.5, depth_params: DepthSegmentParams = DepthSegmentParams()) -> TargetMask:
    """The target's mask, every instance, and whether the target is cut by the image edge.

    With a detector checkpoint each detection is an instance (a pixel claimed by several
    belongs to the highest score); the target is the best detection of class `target`, or
    without one the detection nearest the image centre. Without a checkpoint the depth
    segmenter's objects are the instances and its target is the object nearest the centre.
    """
    path = configured_checkpoint(checkpoint)
    if path is None:
        found = depth_instances(frame, depth_params)
        mask, instances, label = found.target_mask, found.labels, found.target_label
    else:
        detections = sorted(_detector(path).predict(frame.color_rgb, score_threshold=score_threshold),
                            key=lambda d: -d.score)
        instances = np.zeros(frame.depth_m.shape, dtype=np.int32)
        for k, d in reversed(list(enumerate(detections, start=1))):   # the best score is painted last
            instances[d.mask] = k
        candidates = [k for k, d in enumerate(detections, start=1) if target is None or d.label == target]
        if not candidates:
            label = 0
        elif target is not None:
            label = candidates[0]
        else:
            label = candidates[_nearest_centre([instances == k for k in candidates])]
        mask = instances == label if label else np.zeros(frame.depth_m.shape, dtype=bool)
    cut = bool(mask.any()) and edge_contact(mask, frame.depth_m).cut
    return TargetMask(mask, cut, instances, int(label))


def segment(frame: Frame, checkpoint: str | Path | None = None, target: str | None = None,
            score_threshold: float = 0.5, depth_params: DepthSegmentParams = DepthSegmentParams()) -> np.ndarray:
    """(H,W) bool mask of the target object (`segment_target(...).mask`)."""
    return segment_target(frame, checkpoint, target, score_threshold, depth_params).mask
