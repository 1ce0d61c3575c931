"""The object's compliance across the jaws (the paper cup's 600 N/m), and the ball's FSR dropout on the arm (a physical one).

- Which objects are modelled compliant: only those well below the MG995's band stiffness.
- The cup squeezed by a known force moves the jaws' sliders by force / 600 N/m (within 15 %);
  a rigid cup (stiffness inf) does not move them.
- A 5 deg servo step on the cup adds about what its wall and the servo's band in series give
  (~2.3 N), not the servo's stall (~12 N) that the rigid cup saw.
- grip_and_lift("paper_cup") holds it under its 4 N crush force for seeds 0-7.
- The ball, seed 2, picked on the arm: the FSRs read zero after the lift notice because the ball
  is still on the table, untouched by the pads, while the tool rises past it: no contact with the
  gripper is missing from the read-out.
"""

import math

import mujoco
import numpy as np
import pytest

from gripsense.emulator import actuator
from gripsense.objects import OBJECTS, get_object
from gripsense.world import World, bodies
from gripsense.world.board_loop import grasp_height_m, grip_and_lift
from gripsense.world.world import with_physics

CUP = get_object("paper_cup")


def _cup_world(spec=CUP):
    return World(spec, tcp_pos=(0.0, 0.0, grasp_height_m(spec)), ideal_sensors=True)


def _squeeze_gap(w: World, force_n: float, seconds: float) -> tuple[float, float]:
    """Squeeze with a constant jaw force until settled; the slider gap and the mean pad normal force."""
    w.jaw_force_override_n = force_n
    w.run(seconds)
    return w.slider_gap_m(), float(np.mean(w.jaw_normal_n))


def test_only_objects_well_below_the_servos_band_stiffness_are_compliant():
    # 0.92 N m x 0.7 / (4 x (27.7 mm)^2 x 4 deg) at 60 deg
    assert bodies.servo_band_stiffness_n_per_m() == pytest.approx(3005.6, rel=1e-3)
    modelled = {n: bodies.jaw_stiffness_n_per_m(s) for n, s in OBJECTS.items()}
    assert modelled == {"ball": None, "bottle": None, "paper_cup": 600.0, "box": None, "wooden_block": None}
    assert bodies.jaw_stiffness_n_per_m(with_physics(CUP, stiffness_n_per_m=math.inf)) is None
    w = _cup_world()
    assert w.names["mounts"] == ["mount_l", "mount_r"]
    k = [w.model.jnt_stiffness[mujoco.mj_name2id(w.model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in w.names["mounts"]]
    assert k == [1200.0, 1200.0]                       # two springs of 2 k in series: k across the jaws
    assert World(get_object("bottle"), tcp_pos=(0.0, 0.0, 0.08)).names["mounts"] == []


def test_squeezing_the_cup_moves_the_jaws_by_force_over_its_catalogue_stiffness():
    w = _cup_world()
    g1, f1 = _squeeze_gap(w, 2.0, 2.5)                 # closes (back-EMF damped) and settles
    g2, f2 = _squeeze_gap(w, 3.5, 0.8)
    assert f1 == pytest.approx(2.0, rel=0.03) and f2 == pytest.approx(3.5, rel=0.03)   # all on the pads
    k = (f2 - f1) / (g1 - g2)
    assert k == pytest.approx(CUP.stiffness_n_per_m, rel=0.15), f"{k:.0f} N/m across the jaws"
    assert w.jaw_gap_m() > w.slider_gap_m() + 0.005    # the pads gave, the sliders went on
    # the same squeeze on a rigid cup barely moves the jaws: the test tells the two apart
    r = _cup_world(with_physics(CUP, stiffness_n_per_m=math.inf))
    h1, _ = _squeeze_gap(r, 2.0, 2.5)
    h2, _ = _squeeze_gap(r, 3.5, 0.8)
    assert 1.5 / (h1 - h2) > 5 * CUP.stiffness_n_per_m


def _pulse_for(theta_rad: float) -> int:
    lo, hi = 500, 2500
    for _ in range(40):                                # pulse_to_angle_rad is monotonic
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if actuator.pulse_to_angle_rad(mid) < theta_rad else (lo, mid)
    return int(round(hi))


def _step_5deg(spec) -> tuple[float, float]:
    """Close the servo to ~1 N on the cup, then 5 deg further: the pad force before and after."""
    w = _cup_world(spec)
    contact_gap = 2 * spec.bottom_radius_m + 2 * (spec.radius_m - spec.bottom_radius_m) * (
        grasp_height_m(spec) + 0.022) / spec.height_m + 2 * 0.0025      # the lip, at the pads' top
    theta0 = actuator.angle_for_gap_rad(contact_gap) + math.radians(1.0)
    w.run(1.5, _pulse_for(theta0))
    before = float(np.mean(w.jaw_normal_n))
    w.run(1.0, _pulse_for(theta0 + math.radians(5.0)))
    return before, float(np.mean(w.jaw_normal_n))


def test_a_5_deg_servo_step_on_the_cup_adds_what_its_wall_gives_not_the_stall():
    before, after = _step_5deg(CUP)
    assert 0.2 < before < 2.0
    # wall 600 N/m x 2 x 26 mm/rad = 0.54 N/deg in series with the band's ~3.1 N/deg: ~2.3 N for 5 deg
    assert 1.5 < after - before < 3.2 and after < CUP.crush_force_n, (before, after)
    r_before, r_after = _step_5deg(with_physics(CUP, stiffness_n_per_m=math.inf))
    assert r_after > 6.0, (r_before, r_after)          # rigid: the servo runs to its stall


@pytest.mark.parametrize("seed", range(8))
def test_the_board_holds_the_cup_under_its_crush_force(seed):
    r = grip_and_lift("paper_cup", seed=seed, hold_s=1.0)
    assert r.ok and r.rise_m > 0.095, r.reason
    assert r.verdict.peak_force_n < CUP.crush_force_n and not r.verdict.damaged


# A ball pick that fails with the object leaving the jaws on the realistic profile. Seed 2 was
# this trial until the arm's bench errors (TCP offset, repeatability) were applied: they move the
# grasp by about a millimetre, and seed 2's ball is now carried (6, 8, 9, 11 of 0-11 fail so).
# With the table height, the servo's offset and backlash and the link latency applied too, 2, 7,
# 9, 10 and 11 of 0-11 fail so (6 is carried): 9, which failed both times.
BALL_DROPOUT_SEED = 9


def test_the_balls_fsr_dropout_on_the_arm_is_the_ball_left_on_the_table_not_a_lost_contact(monkeypatch):
    # Without the host's re-grip (pipeline.gripper.MAX_REGRIPS = 0), as the pick was when found.
    from gripsense.pipeline import gripper as pick_gripper
    from gripsense.pipeline.pick import REASON_LEFT_JAWS, PickOptions, run_pick
    monkeypatch.setattr(pick_gripper, "MAX_REGRIPS", 0)
    rec = []

    def on_rig(rig):
        w = rig.world
        grip = sorted(w._grip_geoms)
        own = w._contacts

        def contacts():
            out = own()
            d, t = w.data, w._target_body
            f6, on_gripper, on_table = np.zeros(6), 0.0, False
            for i in range(d.ncon):                  # every contact of the ball, independently of _contacts
                g1, g2 = d.contact.geom[i]
                if (w._geom_body[g1] == t) == (w._geom_body[g2] == t):
                    continue
                other = g2 if w._geom_body[g1] == t else g1
                if other == w._table_geom:
                    on_table = True
                elif other in grip:
                    mujoco.mj_contactForce(w.model, d, i, f6)
                    on_gripper += abs(f6[0])
            rec.append((w.t_s, sum(out), on_gripper, on_table, float(d.xipos[t][2]), float(d.xpos[w._carriage][2])))
            return out

        w._contacts = contacts

    r = run_pick(PickOptions(sim=True, object="ball", seed=BALL_DROPOUT_SEED, quiet=True, physics="mujoco"), on_rig=on_rig)
    assert not r.success and REASON_LEFT_JAWS in r.failure_reason      # the finding, reproduced
    t, fsr, grip, table, z, tcp = (np.array(c) for c in zip(*rec))
    touch = int(np.argmax(grip > 0.0))                 # a pad first touches the ball: the grasp height
    lifted_from = int(np.argmax(z > z[0] + 0.005))
    k = np.arange(len(t))
    zero = (fsr == 0.0) & (k > touch) & (k < lifted_from) & (tcp > tcp[touch] + 0.002)
    assert zero.sum() > 900                            # ~1 s of the lift with the FSRs at zero
    # the read-out lost nothing: no gripper contact on the ball carries force then
    assert grip[zero].max() < 1e-6
    # the ball stood on the table, untouched, while the tool rose past it
    assert table[zero].all() and np.ptp(z[zero]) < 0.0005
    assert tcp[zero].max() - tcp[zero].min() > 0.015
    # and was carried once the board's slip compensation closed on it
    assert z.max() > z[0] + 0.05 and fsr[lifted_from:lifted_from + 500].min() > 1.0


def test_the_host_grips_again_when_one_jaw_is_unloaded_after_contact():
    # The same trial with the re-grip: after the settle one jaw's sensors read under the contact
    # threshold, the host opens and closes again on the ball the first pad pushed between the
    # jaws, and the ball is carried and placed (the world's verdict, not the board's).
    from gripsense.pipeline.pick import PickOptions, run_pick
    r = run_pick(PickOptions(sim=True, object="ball", seed=BALL_DROPOUT_SEED, quiet=True, physics="mujoco"))
    assert r.regrips >= 1
    assert r.success, r.failure_reason
    assert not r.outcome["dropped"] and r.outcome["lifted"] and r.outcome["place_error_m"] < 0.03
    assert [e["kind"] for e in r.events].count("contact") == r.regrips + 1
