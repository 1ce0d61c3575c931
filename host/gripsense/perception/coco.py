"""COCO-format instance masks: write them from label images, read them back as Mask R-CNN targets.

Polygons (from OpenCV contours) and uncompressed RLE are supported, which is what gripsense
and most labelling tools write; compressed RLE strings need pycocotools and are refused with
a message saying so.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gripsense.errors import InputError


def mask_to_polygons(mask: np.ndarray) -> list[list[float]]:
    """COCO polygons [x1, y1, x2, y2, ...] of the outer contours of a bool mask (pixel centres)."""
    import cv2

    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    return [c.reshape(-1).astype(float).tolist() for c in contours if len(c) >= 3]


def polygons_to_mask(polygons: list[list[float]], height: int, width: int) -> np.ndarray:
    import cv2

    mask = np.zeros((height, width), dtype=np.uint8)
    for poly in polygons:
        pts = np.round(np.asarray(poly, dtype=float).reshape(-1, 2)).astype(np.int32)
        cv2.fillPoly(mask, [pts], 1)
    return mask.astype(bool)


def segmentation_to_mask(seg, height: int, width: int) -> np.ndarray:
    if isinstance(seg, list):
        return polygons_to_mask(seg, height, width)
    if isinstance(seg, dict) and isinstance(seg.get("counts"), list):
        # Uncompressed RLE: alternating run lengths of 0 and 1, column-major.
        flat = np.zeros(height * width, dtype=bool)
        pos, value = 0, False
        for run in seg["counts"]:
            flat[pos:pos + run] = value
            pos += run
            value = not value
        return flat.reshape(width, height).T
    raise InputError("annotation uses compressed RLE: convert it to polygons or install pycocotools")


def write_coco(path: Path, images: list[dict], annotations: list[dict], categories: list[str]) -> None:
    """Write a COCO instance-segmentation file; `categories` get ids 1.. in order."""
    doc = {"info": {"description": "gripsense instance masks"},
           "images": images, "annotations": annotations,
           "categories": [{"id": i + 1, "name": name, "supercategory": "object"} for i, name in enumerate(categories)]}
    path.write_text(json.dumps(doc))


class CocoInstances:
    """A COCO instance-segmentation dataset: image i -> (RGB uint8, boxes, labels 1..K, masks)."""

    def __init__(self, annotation_file: str | Path, image_root: str | Path | None = None):
        path = Path(annotation_file)
        if path.is_dir():
            path = path / "annotations.json"
        if not path.is_file():
            raise InputError(f"COCO annotations {path} do not exist: give a folder made by "
                             "`gripsense dataset synth-detection` or a COCO .json file")
        try:
            doc = json.loads(path.read_text())
            self.images = doc["images"]
            cats = sorted(doc["categories"], key=lambda c: c["id"])
            anns = doc["annotations"]
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise InputError(f"COCO annotations {path} are malformed ({exc}): need images, annotations, categories") from None
        self.root = Path(image_root) if image_root else path.parent
        self.classes = [c["name"] for c in cats]
        self._label = {c["id"]: i + 1 for i, c in enumerate(cats)}    # contiguous labels, 0 = background
        self._anns: dict[int, list[dict]] = {img["id"]: [] for img in self.images}
        for a in anns:
            if not a.get("iscrowd", 0) and a["image_id"] in self._anns:
                self._anns[a["image_id"]].append(a)
        if not self.images:
            raise InputError(f"COCO annotations {path} list no images")

    def __len__(self) -> int:
        return len(self.images)

    def load(self, index: int) -> tuple[np.ndarray, dict]:
        import cv2

        info = self.images[index]
        file = self.root / info["file_name"]
        bgr = cv2.imread(str(file), cv2.IMREAD_COLOR)
        if bgr is None:
            raise InputError(f"image {file} is missing or unreadable: the dataset folder is incomplete")
        h, w = bgr.shape[:2]
        masks, boxes, labels = [], [], []
        for a in self._anns[info["id"]]:
            m = segmentation_to_mask(a["segmentation"], h, w)
            if not m.any():
                continue
            ys, xs = np.nonzero(m)
            masks.append(m)
            boxes.append([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
            labels.append(self._label[a["category_id"]])
        target = {"boxes": np.asarray(boxes, dtype=np.float32).reshape(-1, 4),
                  "labels": np.asarray(labels, dtype=np.int64),
                  "masks": np.asarray(masks, dtype=np.uint8).reshape(-1, h, w)}
        return bgr[..., ::-1].copy(), target
