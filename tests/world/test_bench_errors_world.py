"""The bench errors the world itself carries, hidden from the host: the table's height, the
servo's pulse-to-angle offset and backlash, the link's latency (real MuJoCo, the Python board).
Each test compares the same trial with and without the one error, so it fails if the error is
not applied."""

import math
from contextlib import ExitStack
from dataclasses import replace

import numpy as np
import pytest

from gripsense.camera.synthetic import Placement, overhead_view
from gripsense.config.cell import load_cell
from gripsense.emulator import actuator
from gripsense.emulator.board import EmulatedBoard
from gripsense.objects import get_object
from gripsense.pipeline.scenario import draw_scenario
from gripsense.pipeline.world_rig import APPLIED_ERRORS, NOT_APPLIED_ERRORS, WorldRig
from gripsense.world import World, vacuum
from gripsense.world import bench_errors as be
from gripsense.world.camera import WorldCamera
from gripsense.world.gripper import angle_for_travel_rad

MM, DEG = 1e-3, math.pi / 180.0
BOX_AT = (0.28, 0.02, 0.4)
VIEW = overhead_view(0.275, 0.0, 0.475)


def _only(**fields) -> be.BenchErrors:
    """The ideal bench with one error set."""
    return replace(be.ideal(0), **fields)


def test_every_drawn_error_is_applied_by_the_mujoco_pick():
    assert set(APPLIED_ERRORS) >= {"table_height", "servo_backlash", "servo_offset", "link_latency"}
    assert NOT_APPLIED_ERRORS == ()


# --- table height -----------------------------------------------------------------------------

@pytest.mark.parametrize("dz", [3 * MM, -3 * MM])
def test_the_table_and_the_object_on_it_stand_at_the_true_height(dz):
    pl = Placement(get_object("box"), *BOX_AT)
    ideal, off = World(pl, errors=be.ideal(0)), World(pl, errors=_only(table_height_error_m=dz))
    assert off.table_z_m == dz and ideal.table_z_m == 0.0
    for w in (ideal, off):
        w.run(0.3)                      # it rests there: it neither falls nor floats
    assert off.object_pose()[2, 3] - ideal.object_pose()[2, 3] == pytest.approx(dz, abs=0.05 * MM)
    assert ideal.object_pose()[2, 3] == pytest.approx(pl.T_base_object[2, 3], abs=0.3 * MM)   # contact depth


def test_the_camera_sees_the_table_where_the_physics_has_it():
    pl = Placement(get_object("box"), *BOX_AT)
    z = {}
    for dz in (0.0, 3 * MM):
        w = World(pl, errors=_only(table_height_error_m=dz))
        r = WorldCamera(w, VIEW, seed=1, errors=w.errors).capture_render()
        table = (r.owner == 0) & np.isfinite(r.points_base_m[..., 2])
        top = r.owner == 1
        z[dz] = (float(np.median(r.points_base_m[..., 2][table])), float(np.median(r.points_base_m[..., 2][top])),
                 float(np.median(r.depth_true_m[table])))
    assert z[0.0][0] == pytest.approx(0.0, abs=1e-6)
    assert z[3 * MM][0] == pytest.approx(3 * MM, abs=1e-6)                    # the table plane
    assert z[3 * MM][1] - z[0.0][1] == pytest.approx(3 * MM, abs=0.1 * MM)     # the box's top
    assert z[0.0][2] - z[3 * MM][2] == pytest.approx(3 * MM, abs=0.2 * MM)     # nearer the camera


def _seal_height(dz: float) -> float:
    """A vacuum approach onto the box's top that stops when the cup seals (pump on, 5 mm/s): the TCP's z."""
    spec = get_object("box")
    w = World(spec, tool="vacuum", tcp_pos=(0.0, 0.0, spec.top_height_m + 0.02), ideal_sensors=True,
              errors=_only(table_height_error_m=dz))
    w.set_vacuum(True)
    w.move_gripper((0.0, 0.0, spec.top_height_m - 0.01), speed_m_s=0.005)
    while w.moving:
        s = w.step()
        if s.pressure_pa < -60000.0:         # the board's seal threshold (paper)
            return float(w.gripper_pose()[2, 3])
    raise AssertionError("the cup never sealed")


def test_a_higher_table_seals_the_cup_earlier_a_lower_one_later():
    z0, up, down = _seal_height(0.0), _seal_height(3 * MM), _seal_height(-3 * MM)
    assert up - z0 == pytest.approx(3 * MM, abs=0.5 * MM)
    assert z0 - down == pytest.approx(3 * MM, abs=0.5 * MM)


def _jaw_grip_height(dz: float) -> tuple[float, tuple[float, float]]:
    """The jaws closed on the bottle with the TCP at 8 cm (the host's belief): the pads' centre above the bottle's base."""
    w = World("bottle", tcp_pos=(0.0, 0.0, 0.08), seed=1, errors=_only(table_height_error_m=dz))
    w.run(1.0, servo_pulse_us=1300)
    return float(w.gripper_pose()[2, 3] - w.object_pose()[2, 3]), w.jaw_normal_n


def test_a_lower_table_puts_the_jaws_higher_on_the_object():
    h0, n0 = _jaw_grip_height(0.0)
    h1, n1 = _jaw_grip_height(-3 * MM)
    assert h1 - h0 == pytest.approx(3 * MM, abs=0.2 * MM)
    assert min(n0) > 1.0 and min(n1) > 1.0          # gripped either way


# --- the servo ----------------------------------------------------------------------------------

def _jaw_angle_after(pulses_us, errors, seconds=0.6) -> float:
    """The jaws (nothing between them: the bottle stands 30 cm away) driven through `pulses_us`
    in turn, each held `seconds`; the jaw angle the linkage has at the end (rad)."""
    w = World("bottle", tcp_pos=(0.3, 0.3, 0.08), seed=2, errors=errors)
    for p in pulses_us:
        w.run(seconds, servo_pulse_us=p)
    return angle_for_travel_rad(float(w.data.qpos[w._jaw_qpos[0]]))


def _pulse(deg: float) -> int:
    return int(round(500 + deg / 180.0 * 2000))


def test_the_servo_offset_moves_the_jaws_by_it():
    nominal = actuator.pulse_to_angle_rad(_pulse(40.0))
    ideal = _jaw_angle_after([_pulse(40.0)], be.ideal(0))
    off = _jaw_angle_after([_pulse(40.0)], _only(servo_offset_rad=2.0 * DEG))
    assert ideal == pytest.approx(nominal, abs=0.05 * DEG)
    assert off - ideal == pytest.approx(2.0 * DEG, abs=0.05 * DEG)
    assert be.servo_target_rad(_pulse(40.0), _only(servo_offset_rad=2.0 * DEG)) == pytest.approx(off, abs=0.05 * DEG)


def test_backlash_leaves_the_jaws_a_backlash_apart_after_a_reversal():
    b = 1.5 * DEG
    e = _only(servo_backlash_rad=b)
    from_open = _jaw_angle_after([_pulse(30.0), _pulse(40.0)], e)      # closing onto 40 deg
    from_closed = _jaw_angle_after([_pulse(50.0), _pulse(40.0)], e)    # reversed onto 40 deg
    assert from_closed - from_open == pytest.approx(b, abs=0.15 * DEG)
    # the jaw rests half the play short of the servo on the way in, half past it on the way back
    assert from_open == pytest.approx(40.0 * DEG - b / 2, abs=0.1 * DEG)
    # the same rule as bench_errors.Backlash, settled
    ref = be.Backlash(e)
    for p in (_pulse(50.0), _pulse(40.0)):
        jaw = ref.from_pulse(p)
    assert from_closed == pytest.approx(jaw, abs=0.1 * DEG)
    # without play the two approaches end at the same angle
    ideal = [_jaw_angle_after(ps, be.ideal(0)) for ps in ([_pulse(30.0), _pulse(40.0)], [_pulse(50.0), _pulse(40.0)])]
    assert abs(ideal[1] - ideal[0]) < 0.05 * DEG


def test_a_reversal_smaller_than_the_play_leaves_the_jaws_where_they_were():
    e = _only(servo_backlash_rad=2.0 * DEG)
    closed = _jaw_angle_after([_pulse(30.0), _pulse(40.0)], e)
    back = _jaw_angle_after([_pulse(30.0), _pulse(40.0), _pulse(39.0)], e)   # 1 deg back: inside the play
    assert back == pytest.approx(closed, abs=0.05 * DEG)


# --- the link -----------------------------------------------------------------------------------

def test_the_link_holds_the_boards_frames_for_the_latency():
    board = EmulatedBoard()
    board.read_output()
    board.set_link_latency(3)
    board.log(1, "hello")                      # queued at this sample
    seen = []
    for _ in range(5):
        seen.append(board.output_waiting > 0)
        board.step(1)
    assert seen == [False, False, False, True, True]


def _servo_response(profile: str):
    """A WorldRig (bottle, seed 3); grip_close from the host: (board samples until the servo's
    command first changes, the host's clock advance over the request, the drawn latency in
    samples, the samples the board ran)."""
    with ExitStack() as stack:
        rig = WorldRig(load_cell(None), draw_scenario("bottle", 3, profile=profile), stack)
        board = rig.board.port.board
        rig.clock.sync()
        board.trace = []
        board.step(1)
        base = board.trace[-1].servo_cdeg
        board.trace = []
        t0, h0 = board.t, rig.clock.now()
        rig.link.grip_close()
        h1 = rig.clock.now()
        board.step(20)
        changed = [k for k, r in enumerate(board.trace) if r.servo_cdeg != base]
        return changed[0], h1 - h0, be.latency_steps(rig._errors), board.t - t0


def test_latency_delays_the_servos_first_response_to_a_host_command():
    k_ideal, dt_ideal, n_ideal, _ = _servo_response("ideal")
    k_real, dt_real, n, ran = _servo_response("realistic")
    assert n_ideal == 0 and n >= 1
    assert k_real - k_ideal == n                        # the board acted `latency` ms later
    assert dt_ideal == 0.0
    assert dt_real == pytest.approx(2 * n * 1e-3)       # the host waited for the round trip
    assert ran == 2 * n + 20
