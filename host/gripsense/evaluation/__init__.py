"""Held-out evaluation of perception and grasping: an independent MuJoCo ray caster, its objects and physical criteria.

suite.py: the objects and seeded scenes; meshes.py: the meshes; render.py: Frames from MuJoCo
ray casting with the product's sensor model; truth.py: ground truth and the criteria; run.py:
runs the product and aggregates; report.py: table, JSON, CSV. The command is
`gripsense eval perception` (cli/evaluate.py).
"""
