"""MG995 servo and the parallel-jaw linkage: pulse width -> servo angle (slew, torque limit) -> jaw gap.

Sources and assumptions:
- MG995 (TowerPro datasheet and facts.md): 50 Hz frames, a new pulse width takes effect at the
  next 20 ms frame; 0.17 s/60 deg at 4.8 V no load (about 350 deg/s); stall torque 9.4 kg*cm
  (0.92 N*m) at 4.8 V. The pulse-to-angle map is the firmware's nominal one (500 us = 0 deg,
  2500 us = 180 deg, 11.1 us per degree; facts.md: "a 5 deg step is about 50 us"). The servo's
  position loop is proportional: torque = stall * error / 4 deg, saturating (assumption: MG995s
  reach stall torque a few degrees off target), with a 0.3 deg dead band (about 3 us).
- Linkage (assumption in lieu of the papabravo CAD): each jaw is driven by a 27.7 mm crank,
  x = L (sin(theta - 60 deg) + sin 60 deg), so 0..120 deg of servo closes the gap from 100 mm to
  4 mm; gear and linkage efficiency 0.7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SERVO_FRAME_S = 0.020
NO_LOAD_SPEED_RAD_S = math.radians(60.0) / 0.17
STALL_TORQUE_NM = 0.92
PROPORTIONAL_BAND_RAD = math.radians(4.0)
DEAD_BAND_RAD = math.radians(0.3)
CRANK_M = 0.0277
CRANK_MID_RAD = math.radians(60.0)
OPEN_GAP_M = 0.100
EFFICIENCY = 0.7
MAX_ANGLE_RAD = math.radians(120.0)


def pulse_to_angle_rad(pulse_us: float) -> float:
    """The MG995's target angle for a pulse width (nominal map of the firmware)."""
    return math.radians((pulse_us - 500.0) * 0.09)


def jaw_travel_m(theta_rad: float) -> float:
    """Inward travel of one jaw from the open position."""
    th = min(max(theta_rad, 0.0), MAX_ANGLE_RAD)
    return CRANK_M * (math.sin(th - CRANK_MID_RAD) + math.sin(CRANK_MID_RAD))


def gap_m(theta_rad: float) -> float:
    """Distance between the two pad surfaces (uncompressed)."""
    return OPEN_GAP_M - 2.0 * jaw_travel_m(theta_rad)


def travel_rate_m_per_rad(theta_rad: float) -> float:
    """d(travel)/d(theta) of one jaw."""
    th = min(max(theta_rad, 0.0), MAX_ANGLE_RAD)
    return CRANK_M * math.cos(th - CRANK_MID_RAD)


def angle_for_gap_rad(gap: float) -> float:
    """Inverse of gap_m on 0..120 deg (clamped)."""
    travel = (OPEN_GAP_M - gap) / 2.0
    s = min(max(travel / CRANK_M - math.sin(CRANK_MID_RAD), -1.0), 1.0)
    return min(max(math.asin(s) + CRANK_MID_RAD, 0.0), MAX_ANGLE_RAD)


@dataclass
class Servo:
    """The MG995 as a rate- and torque-limited position servo; angle in rad, 0 = open."""

    angle_rad: float = 0.0
    target_rad: float | None = None   # None: no pulses received yet (the servo is limp)
    pending_pulse_us: int | None = None
    frame_phase_s: float = 0.0        # time of the next 20 ms frame
    t_s: float = 0.0

    def command(self, pulse_us: int | None) -> None:
        """The pulse width the board currently outputs (latched at the next frame)."""
        self.pending_pulse_us = pulse_us

    def step(self, dt_s: float, load_torque_nm: float) -> None:
        """Advance by dt; load_torque opposes closing (the grip reaction through the linkage)."""
        self.t_s += dt_s
        if self.t_s >= self.frame_phase_s:
            self.frame_phase_s += SERVO_FRAME_S
            if self.pending_pulse_us is not None:
                self.target_rad = pulse_to_angle_rad(self.pending_pulse_us)
        if self.target_rad is None:
            return
        error = self.target_rad - self.angle_rad
        if abs(error) <= DEAD_BAND_RAD:
            return
        drive = STALL_TORQUE_NM * max(-1.0, min(1.0, error / PROPORTIONAL_BAND_RAD))
        if error > 0:
            margin = drive - load_torque_nm
            if margin <= 0:
                return   # stalled against the object: the gear train does not back-drive
            speed = NO_LOAD_SPEED_RAD_S * min(1.0, margin / STALL_TORQUE_NM * 4.0)
            self.angle_rad = min(self.target_rad, self.angle_rad + speed * dt_s)
        else:
            speed = NO_LOAD_SPEED_RAD_S * min(1.0, -drive / STALL_TORQUE_NM * 4.0)
            self.angle_rad = max(self.target_rad, self.angle_rad - speed * dt_s)


def load_torque_nm(normal_force_n: float, theta_rad: float) -> float:
    """Servo torque needed to hold a normal force on both jaws: 2 N dx/dtheta / efficiency."""
    return 2.0 * normal_force_n * travel_rate_m_per_rad(theta_rad) / EFFICIENCY
