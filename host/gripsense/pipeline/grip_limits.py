"""How hard the board may squeeze this object: a lower force limit for open, thin-walled containers.

The paper's firmware closes to contact (0.4 N) and then compensates in 5° steps; a heavy, slippery
bottle needs that, but a paper cup buckles at about 4 N across its wall, and one step too many
crushes it. The board's `max_grip_force_mn` stops closing and compensating at a summed force, so
the host lowers it for an object that looks like an open container: seen from above, part of the
surface inside its rim lies well below the rim (one sees into it), or, lying on its side, its
outline tapers as a cone's does (both tests: `perception.containers`).

It also sets where the first close stops. The paper's stage 1 ends at the first sensor over 0.4 N,
and the lift then relies on compensation: on the clearing tables a half-kilogram bottle at a
friction of 0.27 needs about 18 N summed, and it left the jaws at the lift's start while the
5 degree steps came one per hold-off. The cell's `[gripper] first_grip_threshold_n` lets the close
run on to a firmer first grip for every object that does not look like an open container; those
keep `[thresholds] contact_threshold_n`.
"""

from __future__ import annotations

import numpy as np

from gripsense.perception.containers import looks_like_lying_cup, looks_like_open_container


def contact_threshold_mn(open_container: bool, cell) -> int:
    """The board's contact_threshold_mn for this grasp: the cell's contact threshold for an open
    container, its (firmer or equal) first grip threshold for anything else."""
    force_n = cell.thresholds.contact_threshold_n if open_container else cell.gripper.first_grip_threshold_n
    return int(round(force_n * 1000))


def max_grip_force_mn(points_base: np.ndarray, gripper_config) -> tuple[int, bool]:
    """(the board's max_grip_force_mn for this object, whether it looked like an open container:
    its inside seen, or a cup lying on its side)."""
    open_container = looks_like_open_container(points_base) or looks_like_lying_cup(points_base)
    force_n = gripper_config.open_container_max_force_n if open_container else gripper_config.max_grip_force_n
    return int(round(force_n * 1000)), open_container
