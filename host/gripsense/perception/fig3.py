"""The paper's Fig. 3 on synthetic renders: the vacuum decision for each of the five objects.

Each object stands at a seeded random placement and the simulated D435i looks down at it;
the mask comes from the segmenter (depth by default), the cloud goes to the base frame, and
the decision is made twice: as gripsense makes it and as the paper's algorithm alone does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gripsense.camera.synthetic import scene_camera
from gripsense.objects import OBJECTS
from gripsense.perception.pointcloud import object_cloud
from gripsense.perception.segment import segment
from gripsense.vacuum import VacuumDecision, VacuumParams, check

PAPER_DIAMETERS_M = {"ball": 0.0254, "box": 0.0868}   # the two the paper states (Section IV)
PAPER_SUITABLE = {"ball": False, "bottle": False, "paper_cup": False, "box": True, "wooden_block": True}


@dataclass
class Fig3Row:
    name: str
    points: np.ndarray
    ours: VacuumDecision
    paper: VacuumDecision
    mask_iou: float

    def to_dict(self) -> dict:
        return {"object": self.name, "points": len(self.points), "mask_iou": round(self.mask_iou, 4),
                "suitable": self.ours.suitable, "diameter_m": round(self.ours.diameter_m, 5),
                "paper_algorithm_suitable": self.paper.suitable,
                "paper_algorithm_diameter_m": round(self.paper.diameter_m, 5),
                "paper_reported_suitable": PAPER_SUITABLE[self.name],
                "paper_reported_diameter_m": PAPER_DIAMETERS_M.get(self.name)}


def reproduce(seed: int = 0, params: VacuumParams = VacuumParams(), checkpoint=None, tilt_rad: float = 0.0) -> list[Fig3Row]:
    rows = []
    for i, name in enumerate(OBJECTS):
        frame = scene_camera(name, seed * 101 + i, tilt_rad=tilt_rad).capture()
        mask = segment(frame, checkpoint=checkpoint, target=name)
        truth = frame.truth
        iou = float((mask & truth.mask).sum() / max(1, (mask | truth.mask).sum()))
        points = object_cloud(frame, mask, truth.T_base_camera)
        viewpoint = truth.T_base_camera[:3, 3]
        rows.append(Fig3Row(name, points, check(points, params, viewpoint=viewpoint),
                            check(points, VacuumParams.paper(seed=params.seed), viewpoint=viewpoint), iou))
    return rows
