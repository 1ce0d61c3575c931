"""Is the object vacuum-graspable, and where? The paper's plane / hull / circle check (section II-A).

`check(points_base)` takes the object's point cloud in the arm's base frame and returns a
`VacuumDecision`; `VacuumParams()` holds the paper's values, `VacuumParams.paper()` switches
off what gripsense adds beyond the paper.
"""

from gripsense.vacuum.decision import PlaneCandidate, VacuumDecision, check
from gripsense.vacuum.params import VacuumParams

__all__ = ["check", "VacuumDecision", "VacuumParams", "PlaneCandidate"]
