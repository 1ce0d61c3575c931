"""The bench errors the MuJoCo pick applies beyond the camera's: the arm's TCP offset and
repeatability (world_rig.WorldArm) and the FSR gains (World(errors=...)), hidden from the host.
The table height, the servo's offset and backlash and the link latency: test_bench_errors_world.py."""

from contextlib import ExitStack
from dataclasses import replace

import numpy as np
import pytest

from gripsense.arm.pose import Pose
from gripsense.config.cell import load_cell
from gripsense.emulator.sensors import R_DIVIDER_OHM, R_FSR_AT_1N_OHM
from gripsense.pipeline.scenario import draw_scenario
from gripsense.pipeline.world_rig import WorldRig
from gripsense.world import World
from gripsense.world.bench_errors import arm_pose_reached, draw, fsr_gains

MM = 1e-3


def _moves(profile: str):
    """A WorldRig for the box at seed 2 under `profile`; two straight lines and a joint move.

    Yields per move (host pose, commanded pose, the world's TCP pose, the reached pose the rig drew)."""
    cell = load_cell(None)
    out = []
    with ExitStack() as stack:
        rig = WorldRig(cell, draw_scenario("box", 2, profile=profile), stack)
        arm = rig.arm
        p0 = arm.get_pose()
        for d in ((0.01, 0.02, -0.03), (-0.02, 0.0, 0.01)):
            target = Pose(p0.position_m + np.array(d), p0.rotation)
            arm.move_linear(target)
            world_tcp = arm._planner().tcp_pose(rig.world.joints_rad())
            out.append((arm.get_pose(), target, world_tcp, arm.reached[-1][1] if arm.reached else None))
        q = np.radians(cell.arm.initial_joints_deg)
        arm.move_joints(q)
        target = arm._planner().tcp_pose(q)
        world_tcp = arm._planner().tcp_pose(rig.world.joints_rad())
        out.append((arm.get_pose(), target, world_tcp, arm.reached[-1][1] if arm.reached else None))
        assert np.allclose(arm.get_joints(), q)          # the controller reports the joints it was sent
        errors = rig._errors
    return out, errors


def test_ideal_arm_reaches_the_commanded_pose():
    moves, _ = _moves("ideal")
    for host, cmd, world, _reached in moves:
        assert np.linalg.norm(world.position_m - cmd.position_m) < 0.5 * MM
        assert np.linalg.norm(host.position_m - cmd.position_m) < 1e-6


def test_realistic_arm_is_off_by_the_drawn_error_while_the_host_sees_the_command():
    moves, errors = _moves("realistic")
    assert errors.arm_repeatability_m > 0 and np.linalg.norm(errors.tcp_offset_m) > 0
    # the same draws, replayed from the trial's own stream: what arm_pose_reached says for each move
    rng = errors.arm_rng()
    offsets = []
    for host, cmd, world, reached in moves:
        expected = arm_pose_reached(cmd, errors, rng)
        assert np.linalg.norm(reached.position_m - expected.position_m) < 1e-9
        assert np.linalg.norm(world.position_m - expected.position_m) < 0.2 * MM
        assert np.linalg.norm(host.position_m - cmd.position_m) < 1e-6     # the host is told the command
        offsets.append(np.linalg.norm(world.position_m - cmd.position_m))
    # the error is really there: at least the TCP offset less the repeatability radius on every move
    floor = np.linalg.norm(errors.tcp_offset_m) - errors.arm_repeatability_m
    assert min(offsets) > max(0.05 * MM, floor - 0.2 * MM)


def _squeeze(errors, seed=3):
    w = World("bottle", tcp_pos=(0.0, 0.0, 0.08), seed=seed, errors=errors)
    w.jaw_force_override_n = 8.0         # a fixed squeeze per jaw: the same forces in both worlds
    counts, forces = [], []
    for _ in range(2000):                # the jaws close on the bottle and settle
        s = w.step()
        counts.append(s.fsr_counts)
        forces.append(s.fsr_forces_n)
    return w, np.array(counts[-100:], float), np.array(forces[-100:], float)


def _force_from_counts(c):
    """Invert the nominal divider (conductance proportional to force above 1 N): the force the ADC reading implies."""
    r = (c + 0.5) / 1024.0
    return r / (1.0 - r) / R_DIVIDER_OHM * R_FSR_AT_1N_OHM


def test_fsr_counts_scale_by_the_drawn_gains_against_the_ideal_profile():
    # the drawn FSR gains alone: the draw's table height would stand the bottle up to 2 mm off
    # the ideal one under pads at a fixed height (the squeeze then differs by ~1e-8 N)
    e = replace(draw("realistic", 4), table_height_error_m=0.0)
    w_real, c_real, f_real = _squeeze(e)
    w_ideal, c_ideal, f_ideal = _squeeze(draw("ideal", 4))
    assert [ch.gain for ch in w_real.sensors.channels] == pytest.approx(fsr_gains(e))
    assert [ch.gain for ch in w_ideal.sensors.channels] == [1.0] * 8     # replaced, not compounded
    assert np.array_equal(f_real, f_ideal)                              # the same squeeze
    loaded = f_ideal.mean(axis=0) > 1.0
    assert loaded.all()                                                  # every pad of both jaws presses
    ratio = (_force_from_counts(c_real).mean(axis=0) / _force_from_counts(c_ideal).mean(axis=0))[loaded]
    gains = np.array(fsr_gains(e))[loaded]
    assert ratio == pytest.approx(gains, abs=0.005)
    assert np.max(np.abs(gains - 1.0)) > 0.02        # the draw is big enough for the check to mean something


def test_without_errors_the_sensor_chain_keeps_its_own_gain_draw():
    w = World("bottle", seed=3)
    assert w.errors is None and len({ch.gain for ch in w.sensors.channels}) == 8

