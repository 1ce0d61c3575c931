"""The clearing rig: one `WorldRig` (arm, board, camera, clock) kept over a whole clearing run, its MuJoCo world holding every object of the scene.

A `World` judges its object 0 (`World.judge`), so before each attempt the world is rebuilt with
that attempt's target first and every object where the last world left it (`begin_attempt`);
the arm, the board and the clock go on, so the simulated arm time adds up over the run. Each
attempt places at its own slot (`place_position_m`): the rig's cell is the run's cell with that
[place] position, which the rig's outcome measures the place error against.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from gripsense.camera.synthetic import Placement
from gripsense.clearing.scene import ClutterScene, middle_xy, set_object_pose
from gripsense.pipeline.scenario import Scenario
from gripsense.pipeline.world_rig import WorldRig, axis_elevation_rad

# The attempt is judged once its object has come to rest (a ball set down can roll on after the
# arm has gone): at rest means its centre moves slower than REST_SPEED_M_S and it turns slower
# than REST_SPIN_RAD_S, over REST_HOLD_S on end. Simulated time passes on the run's clock (and
# counts in picks per hour) in REST_STEP_S steps, at most REST_MAX_S: an object still moving
# then (rolling off the table) is judged where it is.
REST_SPEED_M_S = 0.002
REST_SPIN_RAD_S = 0.05
REST_HOLD_S = 0.1
REST_STEP_S = 0.05
REST_MAX_S = 5.0


class ClutterScenario(Scenario):
    """One scene object as the rig's trial: a settled pose in clutter has no rest pose to keep, and
    where it lies is the middle of its local z extent (`WorldRig.outcome`'s rule for any rest but upright)."""

    @property
    def upright(self) -> bool:
        return False


def object_scenario(scene: ClutterScene, k: int, seed: int, profile: str) -> ClutterScenario:
    o = scene.objects[k]
    x, y = middle_xy(o.T_base_object(), o.spec)
    drawn = o.spec.to_dict()
    drawn["size_m"], drawn["colour_rgb"] = list(drawn["size_m"]), list(drawn["colour_rgb"])
    return ClutterScenario(o.name, seed, float(x), float(y), 0.0, o.spec.mass_kg, o.spec.friction_mu, profile,
                           "lying", 0.0, 0.0, drawn)


def grasp_area(cell):
    """Where a clearing attempt may grasp: the pick area and the candidates' slack round it
    (`choose.AREA_SLACK_M`, 2 cm), inside the workspace. An object dropped into the pick area
    rests partly beyond its edge (a box 1 cm past it had its cup grasp refused, and no jaw grasp
    fits it: never tried); the workspace box, which every pose is checked against, is the limit."""
    from gripsense.clearing.choose import AREA_SLACK_M
    from gripsense.config.cell import Box
    a, ws = cell.pick_area, cell.workspace
    return Box(x_m=(max(a.x_m[0] - AREA_SLACK_M, ws.x_m[0]), min(a.x_m[1] + AREA_SLACK_M, ws.x_m[1])),
               y_m=(max(a.y_m[0] - AREA_SLACK_M, ws.y_m[0]), min(a.y_m[1] + AREA_SLACK_M, ws.y_m[1])))


def attempt_cell(run_cell, place_position_m, transfer_height_m: float | None = None):
    """The run's cell as one attempt uses it: its own slot as the [place] position, carried with the
    TCP at `transfer_height_m` (None: the cell's transfer height), grasping in `grasp_area`."""
    motion = run_cell.motion if transfer_height_m is None else replace(run_cell.motion,
                                                                       transfer_height_m=float(transfer_height_m))
    return replace(run_cell, place=replace(run_cell.place, position_m=tuple(float(v) for v in place_position_m)),
                   motion=motion, pick_area=grasp_area(run_cell))


class ClearingRig(WorldRig):
    """`WorldRig` over a scene of several objects; `begin_attempt(k, place)` makes object k the target."""

    def __init__(self, cell, scene: ClutterScene, stack, firmware: str = "emulator", seed: int = 0,
                 profile: str = "realistic"):
        self.scene = scene
        self.run_cell = cell
        self._seed, self._profile = seed, profile
        self.poses = [o.T_base_object() for o in scene.objects]     # table frame, as the scene file has them
        self.order = list(range(len(scene.objects)))                # world object index -> scene object id
        super().__init__(cell, object_scenario(scene, 0, seed, profile), stack, firmware)

    def _build_world(self, tool: str) -> None:
        from gripsense.world.world import World
        q = self.arm._joints.copy() if self.world is None else self.world.arm.q_cmd.copy()
        placements = [Placement(self.scene.objects[k].spec, *self.poses[k][:2, 3]) for k in self.order]
        self.world = World(placements[0], others=placements[1:], tool=tool, seed=self.scenario.seed, arm=True,
                           cell=self.cell, joints_rad=q, errors=self._errors)
        self._world_tool = tool
        for i, k in enumerate(self.order):
            T = self.poses[k].copy()
            T[2, 3] += self.world.table_z_m                          # the real table (bench error) under it
            set_object_pose(self.world, i, T)
        mujoco.mj_forward(self.world.model, self.world.data)
        self.world.restart_judge()

    def read_poses(self) -> None:
        """Where every object lies in the world now (table frame)."""
        for i, k in enumerate(self.order):
            T = self.world.object_pose(i)
            T[2, 3] -= self.world.table_z_m
            self.poses[k] = T

    def begin_attempt(self, k: int, place_position_m, transfer_height_m: float | None = None,
                      rest_xy_m=None) -> None:
        """Object k is the target of the next pick, placed at `place_position_m` (the TCP's slot),
        carried with the TCP at `transfer_height_m` (None: the cell's); `rest_xy_m`: where its
        middle should then come to rest (None: the slot itself), which the world's verdict measures
        the place error from."""
        self.read_poses()
        self._rest_xy = None if rest_xy_m is None else np.asarray(rest_xy_m, float)[:2]
        self.order = [k] + [j for j in range(len(self.scene.objects)) if j != k]
        self.scenario = object_scenario(self.scene, k, self._seed, self._profile)
        self.spec = self.scene.objects[k].spec
        self.placement = Placement(self.spec, self.scenario.x_m, self.scenario.y_m)
        self.cell = attempt_cell(self.run_cell, place_position_m, transfer_height_m)
        self.tool = None
        self._begin_trial()
        self._build_world(self._world_tool)
        self._start_elevation_rad = axis_elevation_rad(self.poses[k])
        self._attach()

    def place_target_xy(self) -> np.ndarray:
        return super().place_target_xy() if getattr(self, "_rest_xy", None) is None else self._rest_xy

    def _begin_trial(self) -> None:
        super()._begin_trial()
        self.settled_s: float | None = None        # how long the judge waited for the object to rest

    def target_moving(self) -> bool:
        """The target's centre or its turn is faster than at rest (REST_SPEED_M_S, REST_SPIN_RAD_S)."""
        v = np.zeros(6)
        mujoco.mj_objectVelocity(self.world.model, self.world.data, mujoco.mjtObj.mjOBJ_BODY,
                                 self.world._target_body, v, 0)
        return float(np.linalg.norm(v[3:])) > REST_SPEED_M_S or float(np.linalg.norm(v[:3])) > REST_SPIN_RAD_S

    def settle(self) -> float:
        """Let the run's clock (and the world) run until the target has rested REST_HOLD_S, at most
        REST_MAX_S; returns the seconds waited."""
        waited = still = 0.0
        while waited < REST_MAX_S and still < REST_HOLD_S:
            self.clock.wait(REST_STEP_S)
            waited += REST_STEP_S
            still = still + REST_STEP_S if not self.target_moving() else 0.0
        return waited

    def outcome(self) -> dict:
        """The world's verdict once the target has come to rest (`settle`, once per attempt)."""
        if self.world is not None and self.tool is not None and self.settled_s is None:
            self.settled_s = self.settle()
        out = super().outcome()
        if out and self.settled_s is not None:
            out["settled_s"] = round(self.settled_s, 3)
        return out

    def _rest_failure(self, final) -> list[str]:
        # out of clutter an object cannot rest as it started (leaning on a neighbour): the place
        # area asks for it on the table, not on another (`on_table`), and within the slot
        return []

    def on_table(self, k: int) -> bool:
        """Object k touches the table (not only other objects): placed, not stacked."""
        w = self.world
        i = self.order.index(k)
        body = w._body[f"obj{i}"]
        table = w._table_geom
        for c in w.data.contact[:w.data.ncon]:
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if table in (g1, g2) and body in (w._geom_body[g1], w._geom_body[g2]):
                return True
        return False

    def object_middle_xy(self, k: int) -> np.ndarray:
        return middle_xy(self.poses[k], self.scene.objects[k].spec)
