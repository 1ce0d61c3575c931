"""The object mask of a frame: Mask R-CNN when a checkpoint is configured, else the depth segmenter.

The checkpoint comes from the `checkpoint` argument or the GRIPSENSE_DETECTOR environment
variable (a file written by `gripsense detector train`).
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from gripsense.camera.frame import Frame
from gripsense.perception.depth_segment import DepthSegmentParams, depth_segment

CHECKPOINT_ENV = "GRIPSENSE_DETECTOR"


@lru_cache(maxsize=2)
def _detector(path: str):
    from gripsense.perception.detector import load_detector

    return load_detector(path)


def configured_checkpoint(checkpoint: str | Path | None = None) -> str | None:
    """The checkpoint to use: the argument, else $GRIPSENSE_DETECTOR, else None (depth segmenter)."""
    value = checkpoint if checkpoint is not None else os.environ.get(CHECKPOINT_ENV)
    return str(value) if value else None


def segment(frame: Frame, checkpoint: str | Path | None = None, target: str | None = None,
            score_threshold: float = 0.5, depth_params: DepthSegmentParams = DepthSegmentParams()) -> np.ndarray:
    """(H,W) bool mask of the target object (`target`: a class name, else the best detection)."""
    path = configured_checkpoint(checkpoint)
    if path is None:
        return depth_segment(frame, depth_params)
    detections = _detector(path).predict(frame.color_rgb, score_threshold=score_threshold)
    if target is not None:
        detections = [d for d in detections if d.label == target]
    if not detections:
        return np.zeros(frame.depth_m.shape, dtype=bool)
    return max(detections, key=lambda d: d.score).mask
