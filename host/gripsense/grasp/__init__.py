"""Parallel-jaw grasp poses from object point clouds: PointNet / PointNet++ and a PCA fallback.

Public surface for the pick pipeline: `predict_grasp(points_base, model=None)` returns a
`GraspPrediction` (quaternion [w, x, y, z] with w >= 0, TCP position in metres, source).
"""

from gripsense.grasp.predict import GraspPrediction, predict_grasp

__all__ = ["GraspPrediction", "predict_grasp"]
