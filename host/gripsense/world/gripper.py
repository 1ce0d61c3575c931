"""The parallel-jaw gripper in MuJoCo: pad and finger geometry, the MG995 drive through the linkage as a jaw force, FSR patches.

The servo and linkage are the emulator's (`emulator.actuator`): pulse -> target angle (latched at
the next 20 ms frame), crank linkage x = L (sin(theta - 60 deg) + sin 60 deg), efficiency 0.7,
stall torque 0.92 N m, no-load speed 0.17 s / 60 deg, proportional band 4 deg. Here the servo is
not integrated kinematically: its angle is read off the jaws' travel through the linkage, and it
drives them with a force. As a DC motor with its supply saturating, the output torque is

    tau = stall * (clip((target - theta) / band, -1, 1) - omega / omega_no_load)

(full voltage: stall torque at rest, zero at the no-load speed; the back-EMF term damps the
jaws), and each jaw gets F = tau * efficiency / (2 dx/dtheta), the linkage's virtual work shared
by the two jaws. A stalled servo squeezes with at most 0.92 * 0.7 / (2 * 27.7 mm * cos(theta -
60 deg)), about 11.6 N at 60 deg, as the emulator's model does. Both jaws are coupled (one servo,
one linkage) by a joint equality, so an off-centre object is pushed to the middle.

Pads and sensors (as `emulator.physics` lays them out): each pad 30 mm wide, 44 mm tall, 2 mm of
silicone; four FSR 400 under each, left jaw rows +15/-5 mm, right jaw +5/-15 mm, columns -6/+6 mm.
The normal force of every MuJoCo contact on a pad (mj_contactForce) is shared among that jaw's
four sensors by the emulator's Gaussian spread (the silicone and backing act as a semi-rigid
plate: sigma 5 mm up the pad, 4 mm across), 80 % of it reaching the sensors (they stand proud
of the jaw under the pad), the pressure centre shifted by the pad's shear moment (tangential load
x 3 mm / normal load). Those forces go through `emulator.sensors.SensorChain` to ADC counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripsense.emulator import actuator
from gripsense.emulator.physics import (PAD_HEIGHT_M, SENSOR_SHARE, SENSOR_U, SENSOR_V, SHEAR_ARM_M,
                                        SPREAD_U_M, SPREAD_V_M)

PAD_WIDTH_M = 0.030                   # emulator physics: 30 mm wide pads fit four FSR 400
PAD_THICKNESS_M = 0.002               # paper: 2 mm silicone films
FINGER_THICKNESS_M = 0.006            # aluminium/PLA finger behind the pad (assumption)
FINGER_LENGTH_M = 0.070               # finger from the palm to the tip (assumption)
TIP_BELOW_PAD_M = 0.003               # the finger tip stands 3 mm past the pad's lower edge (assumption)
JAW_MASS_KG = 0.030                   # one finger with its pad and slider (assumption)
# The MG995's reflected rotor inertia seen at one jaw (assumption: rotor ~5e-8 kg m^2 behind a
# ~1:250 gear train is ~3e-3 kg m^2 at the horn; over the linkage's 27.7 mm crank and two jaws
# that is about 0.2 kg per jaw). It is what makes a closing jaw hit an object with momentum.
JAW_ARMATURE_KG = 0.2
MAX_TRAVEL_M = actuator.jaw_travel_m(actuator.MAX_ANGLE_RAD)     # 48 mm: the 4 mm closed gap
OPEN_HALF_GAP_M = actuator.OPEN_GAP_M / 2.0

# Silicone pad contact (MuJoCo solref/solimp). solref (5 ms, damping ratio 1): the time constant
# at MuJoCo's stability floor of 2-3 timesteps at 1 ms, i.e. the stiffest contact the step can
# carry, critically damped because silicone is lossy and barely rebounds; solimp (0.95, 0.99,
# 2 mm): the constraint hardens over the pad's 2 mm thickness, so a pad pressed to its backing is
# nearly rigid. The grip force is set by the servo, not by this stiffness: the pad only decides
# how deep the object sinks in (about 0.06 mm at 5.5 N on the bottle, measured once).
PAD_SOLREF = (0.005, 1.0)
PAD_SOLIMP = (0.95, 0.99, 0.002, 0.5, 2.0)
# An object's compliance across the jaws (`bodies.jaw_stiffness_n_per_m`, the paper cup's wall)
# sits between each jaw's slider and its finger: the finger and pad ride on a slide joint along
# the closing axis with a spring. Two such springs in series across the jaws, each compressed by
# x = F / k_s, squeeze the object by s = 2 F / k_s, so each is k_s = 2 k for F = k s across the
# jaws. A joint spring is a force in N/m; a contact's solref stiffness would be scaled by
# MuJoCo's mass-normalised impedance and multiplied by however many contact points the pad-wall
# pair has, so it could not be set to a catalogue N/m. The pads' own contacts stay in series:
# on the cup's lip (a thin strip under the pads' top) they soften 600 N/m to about 550 N/m
# (measured, tests/world/test_compliance.py). The spring is damped critically for the mount's
# mass (assumption: a paper wall is lossy and does not ring). The spring is the target's: a
# scene grips its target, and another object in the jaws would be felt through it too.
# What the slider carries of the jaw's 30 g when the finger rides on the spring (assumption:
# slider and bearing block about a third of it); the servo, as before, reads the slider's travel.
SLIDER_MASS_KG = 0.010
MOUNT_DAMPING_RATIO = 1.0
# Finger tips and palm (aluminium/PLA) on an object: as stiff as the 1 ms step carries (the pads'
# time constant), hardening over 0.5 mm. MuJoCo's default (20 ms, width 1 mm) let a finger sink
# 1.6 mm into the paper cup's lip at 3 N: a soft spring of ~1e3 N/m across the jaws that no part
# of the gripper or the object has.
FINGER_SOLREF = (0.005, 1.0)
FINGER_SOLIMP = (0.95, 0.99, 0.0005, 0.5, 2.0)
FINGER_MU = 0.3                       # finger tips (aluminium/PLA) on the objects (assumption)


def angle_for_travel_rad(travel_m: float) -> float:
    """Servo angle for one jaw's inward travel (inverse of actuator.jaw_travel_m, clamped to 0..120 deg)."""
    s = min(max(travel_m / actuator.CRANK_M - math.sin(actuator.CRANK_MID_RAD), -1.0), 1.0)
    return min(max(math.asin(s) + actuator.CRANK_MID_RAD, 0.0), actuator.MAX_ANGLE_RAD)


@dataclass
class ServoDrive:
    """The MG995 as a voltage-saturated DC motor behind a proportional position loop; output: jaw force.

    The bench's servo errors (`bench_errors`, both 0 on the ideal bench): `offset_rad`, the
    angle this unit really drives to for a pulse less the firmware's nominal map
    (`bench_errors.servo_target_rad`); `backlash_rad`, the play between the servo's output (the
    horn, whose angle its position loop controls) and the jaw linkage. The horn stands within
    half the play of the jaw angle the linkage has (`play_rad` = horn - jaw); it drives (and
    brakes) the jaws only from the end of the play it pushes from, until the rotor turns back;
    while it crosses the play (a reversal) it drives nothing, turning at the speed the loop's
    voltage gives it unloaded (a massless horn: the rotor's inertia stays reflected at the jaws,
    `JAW_ARMATURE_KG`; an assumption, the crossing takes a few ms). So a jaw approached
    from the open side rests half the play short of the servo's angle, from the closed side half
    the play past it, a backlash apart (`bench_errors.Backlash`, the same rule, settled). The
    first pulse finds the horn centred in its play.
    """

    frame_phase_s: float = 0.0       # time of the next 20 ms servo frame (seeded by the world)
    target_rad: float | None = None  # None: no pulse yet, the servo is limp
    pending_pulse_us: int | None = None
    t_s: float = 0.0
    torque_nm: float = 0.0
    offset_rad: float = 0.0          # the bench's pulse-to-angle offset of this unit
    backlash_rad: float = 0.0        # the bench's play between horn and linkage
    play_rad: float = 0.0            # horn angle less jaw angle, within +-backlash/2
    horn_rad: float | None = None    # the horn's angle at the last step (None before it moved)
    # True: the board gives the width it outputs now (the Python board, the native core) and the
    # 20 ms frame is this drive's (frame_phase_s). False: each width given is a pulse that has
    # just ended on the pin (the AVR image in simavr, whose Timer1 makes the frames): taken at once.
    framed: bool = True

    def command(self, pulse_us: int | None) -> None:
        """The pulse width the board outputs now; the servo takes it at its next frame (framed),
        or now (a pulse measured on the pin)."""
        self.pending_pulse_us = pulse_us
        if not self.framed and pulse_us is not None:
            self._take(pulse_us)

    def _take(self, pulse_us: int) -> None:
        self.target_rad = actuator.pulse_to_angle_rad(pulse_us) + self.offset_rad

    def jaw_force_n(self, travel_m: float, travel_speed_m_s: float, dt_s: float) -> float:
        """Advance dt; the closing force on each jaw (N, negative opens) at this travel and speed."""
        self.t_s += dt_s
        if self.t_s >= self.frame_phase_s:
            self.frame_phase_s += actuator.SERVO_FRAME_S
            if self.framed and self.pending_pulse_us is not None:
                self._take(self.pending_pulse_us)
        if self.target_rad is None:
            self.torque_nm = 0.0
            return 0.0
        theta = angle_for_travel_rad(travel_m)
        rate = actuator.travel_rate_m_per_rad(theta)            # dx/dtheta of one jaw, >= L/2
        omega = travel_speed_m_s / rate
        if self.backlash_rad > 0.0:
            return self._through_play(theta, omega, rate, dt_s)
        voltage = max(-1.0, min(1.0, (self.target_rad - theta) / actuator.PROPORTIONAL_BAND_RAD))
        self.torque_nm = actuator.STALL_TORQUE_NM * (voltage - omega / actuator.NO_LOAD_SPEED_RAD_S)
        return self.torque_nm * actuator.EFFICIENCY / (2.0 * rate)

    def _through_play(self, theta: float, omega: float, rate: float, dt_s: float) -> float:
        """The drive with play: torque reaches the jaws only through the end of the play the horn pushes from.

        Engaged at one end, the horn drives and brakes the jaws with the rotor (whose inertia is
        the jaws' armature here) until the rotor turns back: torque against the engaged side with
        the jaws at rest or already moving back. Then it crosses the play unloaded and engages the
        other end."""
        half = 0.5 * self.backlash_rad
        horn = theta + self.play_rad
        voltage = max(-1.0, min(1.0, (self.target_rad - horn) / actuator.PROPORTIONAL_BAND_RAD))
        torque = actuator.STALL_TORQUE_NM * (voltage - omega / actuator.NO_LOAD_SPEED_RAD_S)
        edge = 1e-9
        if self.play_rad >= half - edge and (torque >= 0.0 or omega > 0.0):
            side = 1.0                                # pushing the jaws closed, or braking their closing
        elif self.play_rad <= -half + edge and (torque <= 0.0 or omega < 0.0):
            side = -1.0
        else:
            side = 0.0
        if side:
            self.play_rad = side * half
            self.torque_nm = torque
            self.horn_rad = theta + self.play_rad
            return torque * actuator.EFFICIENCY / (2.0 * rate)
        # crossing the play, unloaded: the horn turns at the speed its voltage gives, the jaws coast
        horn_speed = voltage * actuator.NO_LOAD_SPEED_RAD_S
        self.play_rad = min(half, max(-half, self.play_rad + (horn_speed - omega) * dt_s))
        self.horn_rad = theta + self.play_rad
        self.torque_nm = 0.0
        return 0.0


_SENSOR_UV = [[(float(SENSOR_U[i]), float(SENSOR_V[i])) for i in range(4 * j, 4 * j + 4)] for j in (0, 1)]


def sensor_forces(contacts_left: list[tuple[float, float, float]], contacts_right: list[tuple[float, float, float]],
                  shear_left_n: float, shear_right_n: float) -> list[float]:
    """The eight FSR forces (N) from each pad's contacts (u across, v up the pad in m, normal force in N).

    shear_*: the tangential force each pad exerts on the object up its face (N); its moment over
    the pad's 3 mm moves that pad's pressure centre by -shear x arm / normal (emulator physics).
    Plain Python: a few contacts and four sensors per pad.
    """
    out = [0.0] * 8
    for jaw, contacts, shear in ((0, contacts_left, shear_left_n), (1, contacts_right, shear_right_n)):
        total = sum(c[2] for c in contacts if c[2] > 0.0)
        if total <= 0.0:
            continue
        shift = max(-0.01, min(0.01, -shear * SHEAR_ARM_M / total))
        for u, v, fn in contacts:
            if fn <= 0.0:
                continue
            w = [math.exp(-0.5 * (((sv - v - shift) / SPREAD_V_M) ** 2 + ((su - u) / SPREAD_U_M) ** 2))
                 for su, sv in _SENSOR_UV[jaw]]
            scale = SENSOR_SHARE * fn / (sum(w) + 1e-12)
            for k in range(4):
                out[4 * jaw + k] += scale * w[k]
    return out


PAD_HALF_HEIGHT_M = PAD_HEIGHT_M / 2.0
SENSOR_POSITIONS_M = np.stack([SENSOR_U, SENSOR_V], axis=1)    # (u, v) on the pad, for traces
