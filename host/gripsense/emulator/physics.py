"""Physics of the gripper world: jaws squeezing an object on silicone pads, lift, slide, drop, crush, vacuum.

One `World.step(pulse_us)` advances 1 ms (the firmware's sample period) and returns the true
forces on the eight FSRs and the vacuum line pressure. Every parameter below carries its source;
"assumption" means a stated engineering estimate, not a measurement.

Model, per millisecond:
- servo (actuator.py) -> gap between the pad surfaces;
- the object's width across the jaws, as a function of height on the object (shape, bottle ribs,
  cup taper), sampled on 11 strips of 4 mm over the pad's 44 mm height; each strip where the
  width exceeds the gap is squeezed: force = k_strip * squeeze, with the object's stiffness
  and the two silicone pads in series;
- normal force per jaw N -> the four FSRs of that jaw through the pad: each strip's force is
  shared among the jaw's sensors by a Gaussian spread (the 2 mm silicone and backing act as a
  semi-rigid plate, sigma 5 mm vertically, 4 mm across; assumption) and shifted by the shear
  moment (tangential load x 3 mm pad height / N; what changes the readings at lift-off);
- vertical dynamics of the object: gravity, the table, and pad friction as a shear spring with
  Coulomb limits mu_s (catalogue) and mu_k = 0.8 mu_s with a +-10 % fluctuating texture term
  (assumption; it makes sliding noisy, as stick-slip does); slide moves the contact up the object;
- crush when N exceeds the object's crush force (the cup), drop when nothing touches the pads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gripsense.emulator import actuator
from gripsense.objects import ObjectSpec, get_object

G = 9.81
PAD_HEIGHT_M = 0.044                  # pad 44 mm tall, 30 mm wide (assumption, fits four FSR 400)
STRIPS = 11
STRIP_V = (np.arange(STRIPS) - (STRIPS - 1) / 2) * (PAD_HEIGHT_M / STRIPS)   # strip centres, m
# Sensor positions (u across the jaw, v up), m. Left jaw (0-3) rows +15/-5 mm, right jaw (4-7)
# rows +5/-15 mm: projected onto one plane they interleave into a 2 x 4 array (paper Fig. 9c).
SENSOR_U = np.array([-6, 6, -6, 6, -6, 6, -6, 6]) * 1e-3
SENSOR_V = np.array([15, 15, -5, -5, 5, 5, -15, -15]) * 1e-3
SPREAD_V_M = 0.005
SPREAD_U_M = 0.004
SHEAR_ARM_M = 0.003                   # 2 mm silicone + 0.45 mm FSR + film (assumption)
SENSOR_SHARE = 0.8                    # of each jaw's normal force carried by its FSRs (assumption:
                                      # the FSRs stand proud of the jaw under the pad)
PAD_E_PA = 1.0e6                      # silicone film, Shore ~30A (assumption)
PAD_THICKNESS_M = 0.002               # paper: 2 mm silicone films
CONTACT_WIDTH_M = 0.006               # width of a line contact after spreading (assumption)
SHEAR_STIFFNESS_N_M = 60000.0         # both pads in shear, G ~0.33 MPa, 240 mm^2, 2 mm (assumption)
SHEAR_DAMPING_RATIO = 0.3             # silicone is lossy (assumption)
KINETIC_RATIO = 0.8                   # mu_k / mu_s (assumption)
TEXTURE_SIGMA = 0.10                  # fluctuation of mu_k while sliding (assumption)
TEXTURE_TAU_S = 0.004
# Sliding silicone shakes the contact (stick-slip, Schallamach waves): while the object slides, each
# pad's pressure centre wanders by up to JITTER_M, growing with slip speed up to JITTER_SPEED_M_S
# (assumption; without it a uniform cylinder sliding steadily would give the FSRs nothing to see).
JITTER_M = 0.0015
JITTER_SPEED_M_S = 0.02
JITTER_TAU_S = 0.003
# Per-object geometry the catalogue does not hold (assumptions): where the pads grip (pad centre
# height above the table) and the surface ripple along the object (PET bottle grip ribs).
GRASP_HEIGHT_M = {"ball": 0.034, "bottle": 0.08, "paper_cup": 0.062, "box": 0.034, "wooden_block": 0.06}
RIPPLE = {"bottle": (0.00025, 0.012)}   # amplitude, period (m)
# Vacuum (assumptions): a flat face must hold the 17 mm cup (paper) with margin; pump to -80 kPa
# sealed with tau 80 ms, -15 kPa through a leak, back to 0 with tau 50 ms when off.
VACUUM_FACE = {"box": True, "wooden_block": True}
VACUUM_SEALED_PA, VACUUM_LEAK_PA = -80000.0, -15000.0
VACUUM_TAU_S, VACUUM_RELEASE_TAU_S = 0.08, 0.05


def width_at(spec: ObjectSpec, z: np.ndarray) -> np.ndarray:
    """The object's extent across the jaws at heights z above its base (0 where it has none)."""
    if spec.shape == "sphere":
        r = spec.radius_m
        return 2.0 * np.sqrt(np.clip(r * r - (z - r) ** 2, 0.0, None))
    inside = (z >= 0.0) & (z <= spec.top_height_m)
    if spec.shape == "cylinder":
        w = np.full_like(z, 2.0 * spec.radius_m)
    elif spec.shape == "frustum":
        w = 2.0 * (spec.bottom_radius_m + (spec.radius_m - spec.bottom_radius_m) * z / spec.height_m)
    elif spec.shape == "box":
        w = np.full_like(z, spec.size_m[1])
    else:
        raise ValueError(spec.shape)
    if spec.name in RIPPLE:
        amp, period = RIPPLE[spec.name]
        w = w + 2.0 * amp * np.sin(2.0 * math.pi * z / period)
    return np.where(inside, w, 0.0)


@dataclass
class Lift:
    """A vertical move of the gripper: trapezoidal speed profile."""

    start_z: float
    target_z: float
    speed: float
    accel: float
    t: float = 0.0

    def position(self) -> tuple[float, float, float]:
        """(z, velocity, acceleration) at the profile's current time."""
        dist = abs(self.target_z - self.start_z)
        sign = 1.0 if self.target_z >= self.start_z else -1.0
        v, a = self.speed, self.accel
        t_acc = v / a
        if 2 * (0.5 * a * t_acc ** 2) > dist:          # triangular profile
            t_acc = math.sqrt(dist / a)
            v = a * t_acc
        d_acc = 0.5 * a * t_acc ** 2
        t_flat = (dist - 2 * d_acc) / v if v > 0 else 0.0
        t = self.t
        if t < t_acc:
            s, vel, acc = 0.5 * a * t * t, a * t, a
        elif t < t_acc + t_flat:
            s, vel, acc = d_acc + v * (t - t_acc), v, 0.0
        elif t < 2 * t_acc + t_flat:
            td = t - t_acc - t_flat
            s, vel, acc = d_acc + v * t_flat + v * td - 0.5 * a * td * td, v - a * td, -a
        else:
            s, vel, acc = dist, 0.0, 0.0
        return self.start_z + sign * s, sign * vel, sign * acc

    @property
    def done(self) -> bool:
        return self.position()[1] == 0.0 and self.t > 0


@dataclass
class WorldState:
    """What the world looks like now, for tests, traces and the benchmark (SI units)."""

    t_s: float
    servo_deg: float
    gap_m: float
    normal_force_n: float
    gripper_z_m: float
    object_z_m: float
    slide_m: float
    slide_speed_m_s: float
    sliding: bool
    lifted: bool
    dropped: bool
    crushed: bool
    peak_normal_force_n: float
    vacuum_pa: float


class World:
    """The gripper, one object between its jaws on a table, and the vacuum line; seeded."""

    def __init__(self, obj: str | ObjectSpec = "bottle", *, mu: float | None = None,
                 mass_kg: float | None = None, seed: int = 0, offset_u_m: float | None = None,
                 grasp_height_m: float | None = None, present: bool = True):
        spec = get_object(obj) if isinstance(obj, str) else obj
        self.spec = spec
        self.rng = np.random.default_rng(seed)
        self.mu = spec.friction_mu if mu is None else mu
        self.mass = spec.mass_kg if mass_kg is None else mass_kg
        self.present = present
        self.offset_u = float(self.rng.uniform(-0.003, 0.003)) if offset_u_m is None else offset_u_m
        self.grasp_h0 = GRASP_HEIGHT_M.get(spec.name, spec.top_height_m / 2) if grasp_height_m is None \
            else grasp_height_m
        self.servo = actuator.Servo(frame_phase_s=float(self.rng.uniform(0, actuator.SERVO_FRAME_S)))
        self.t = 0.0
        self.gripper_z = self.grasp_h0            # pad centre height above the table
        self.gripper_v = 0.0
        self.gripper_a = 0.0
        self.object_z = 0.0                       # object base height above the table
        self.object_v = 0.0
        self.slide = 0.0                          # how far the object has slid down through the pads
        self.sticking = True
        self.texture = 0.0
        self.shear = 0.0                          # tangential force on the object, N (up = +)
        self.normal = 0.0
        self.peak_normal = 0.0
        self.crushed = False
        self.lifted = False
        self.dropped = False
        self.lift: Lift | None = None
        self.stiffness = spec.stiffness_n_per_m
        self.vacuum_on = False
        self.cup_on_face = False
        self.vacuum_pa = 0.0
        self._slide_speed = 0.0
        self._jitter = np.zeros(2)
        self._width_key, self._width = None, None
        self._share_key, self._share = None, None
        self._ku = np.exp(-0.5 * ((SENSOR_U - self.offset_u) / SPREAD_U_M) ** 2)

    # -- commands from the arm side --------------------------------------------------------------

    def let_go(self) -> bool:
        """The object was lifted and the pads no longer hold it (released at the place, or dropped)."""
        return self.lifted and self.normal <= 0.0

    def restock(self) -> None:
        """A fresh object of the same kind on the table between the open jaws at the grasp height (the
        next object of a clearing run); the servo and the vacuum line stay as they are."""
        self.gripper_z, self.gripper_v, self.gripper_a, self.lift = self.grasp_h0, 0.0, 0.0, None
        self.object_z = self.object_v = self.slide = self.shear = self.peak_normal = 0.0
        self.sticking, self.lifted, self.dropped, self.crushed = True, False, False, False
        self.stiffness = self.spec.stiffness_n_per_m
        self._width_key = None

    def start_lift(self, height_m: float = 0.10, speed_m_s: float = 0.10, accel_m_s2: float = 2.0) -> None:
        """The arm lifts the gripper by height_m (trapezoidal profile)."""
        self.lift = Lift(self.gripper_z, self.gripper_z + height_m, speed_m_s, accel_m_s2)

    def move_gripper(self, dz_m: float, speed_m_s: float = 0.10, accel_m_s2: float = 2.0) -> None:
        """A vertical move of the gripper by dz_m (down is negative)."""
        self.lift = Lift(self.gripper_z, self.gripper_z + dz_m, speed_m_s, accel_m_s2)

    def set_vacuum(self, on: bool, cup_on_face: bool | None = None) -> None:
        """Switch the pump; cup_on_face says whether the cup touches the object's top face."""
        self.vacuum_on = on
        if cup_on_face is not None:
            self.cup_on_face = cup_on_face

    # -- stepping --------------------------------------------------------------------------------

    def step(self, pulse_us: int | None, dt: float = 0.001) -> np.ndarray:
        """Advance dt with the board's current servo pulse; the eight true FSR forces (N)."""
        self.t += dt
        if self.lift is not None:
            self.lift.t += dt
            self.gripper_z, self.gripper_v, self.gripper_a = self.lift.position()
        self.servo.command(pulse_us)
        gap = actuator.gap_m(self.servo.angle_rad)
        strip_n = self._strip_forces(gap)
        normal = float(strip_n.sum())
        self.normal = normal
        self.servo.step(dt, actuator.load_torque_nm(normal, self.servo.angle_rad))
        self._dynamics(dt, normal)
        if normal > self.peak_normal:
            self.peak_normal = normal
        if self.spec.crush_force_n is not None and normal >= self.spec.crush_force_n and not self.crushed:
            self.crushed = True
            self.stiffness *= 0.3        # a crushed cup wall buckles and stays soft
        self._vacuum(dt)
        return self._sensor_forces(strip_n, normal)

    def _strip_forces(self, gap: float) -> np.ndarray:
        if not self.present:
            return np.zeros(STRIPS)
        # height on the object of each strip: the pad centre is gripper_z above the table
        dz = self.gripper_z - self.object_z
        if dz != self._width_key:                 # most samples: nothing moved vertically
            self._width_key, self._width = dz, width_at(self.spec, dz + STRIP_V)
        squeeze = self._width - gap
        squeeze = np.clip(squeeze, 0.0, None)
        k_obj = self.stiffness / STRIPS
        k_pad = PAD_E_PA * (PAD_HEIGHT_M / STRIPS) * CONTACT_WIDTH_M / PAD_THICKNESS_M / 2.0   # two pads in series
        return squeeze * (k_obj * k_pad / (k_obj + k_pad))

    def _sensor_forces(self, strip_n: np.ndarray, normal: float) -> np.ndarray:
        if normal <= 0.0:
            return np.zeros(8)
        # shear moment: a tangential load on the pad surface moves the pressure centre along v
        shift = float(np.clip(-self.shear / 2.0 * SHEAR_ARM_M / (normal + 1e-9), -0.01, 0.01))
        level = JITTER_M * min(1.0, abs(self._slide_speed) / JITTER_SPEED_M_S)
        key = (shift + level * float(self._jitter[0]), shift + level * float(self._jitter[1]))
        if key != self._share_key:                # unchanged while the grip is still: reuse
            jaw_shift = np.repeat(np.array(key), 4)
            dv = (SENSOR_V[:, None] - (STRIP_V[None, :] + jaw_shift[:, None]))
            w = np.exp(-0.5 * (dv / SPREAD_V_M) ** 2) * self._ku[:, None]
            share = np.empty_like(w)
            for jaw in (slice(0, 4), slice(4, 8)):
                share[jaw] = SENSOR_SHARE * w[jaw] / (w[jaw].sum(axis=0, keepdims=True) + 1e-12)
            self._share_key, self._share = key, share
        return (self._share * strip_n).sum(axis=1)    # not BLAS, whose kernels vary by CPU

    def _dynamics(self, dt: float, normal: float) -> None:
        if (self.object_z == 0.0 and self.object_v == 0.0 and self.gripper_v == 0.0 and self.sticking
                and self.gripper_z - self.grasp_h0 - self.slide == 0.0):
            self.shear, self._slide_speed = 0.0, 0.0
            return                                # resting on the table, pads unloaded in shear
        m = self.mass
        k = SHEAR_STIFFNESS_N_M if normal > 0 else 0.0
        n_sub = max(1, math.ceil(math.sqrt(SHEAR_STIFFNESS_N_M / m) * dt / 0.3))
        h = dt / n_sub
        c = 2.0 * SHEAR_DAMPING_RATIO * math.sqrt(SHEAR_STIFFNESS_N_M * m)
        cap_s = 2.0 * self.mu * normal      # two pads, each pressed with N
        alpha = h / TEXTURE_TAU_S
        noise = self.rng.standard_normal(n_sub)
        start_slide = self.slide
        for i in range(n_sub):
            self.texture += -alpha * self.texture + TEXTURE_SIGMA * math.sqrt(2 * alpha) * noise[i]
            cap_k = 2.0 * KINETIC_RATIO * self.mu * normal * max(0.0, 1.0 + self.texture)
            # elastic shear: how far the pads have moved relative to the object since it last slid
            e = self.gripper_z - self.object_z - self.grasp_h0 - self.slide
            v_rel = self.gripper_v - self.object_v
            t_el = k * e + (c * v_rel if k else 0.0)
            if self.sticking and abs(t_el) <= cap_s:
                shear = t_el
            else:
                self.sticking = False
                shear = max(-cap_k, min(cap_k, t_el))
                if k:
                    # the contact slides so that the elastic shear carries exactly the friction
                    self.slide = self.gripper_z - self.object_z - self.grasp_h0 - shear / k
                if abs(v_rel) < 1e-3 and abs(t_el) <= cap_k:
                    self.sticking = True
            acc = shear / m - G
            on_table = self.object_z <= 0.0
            if on_table and acc <= 0.0:
                self.object_z, self.object_v = 0.0, 0.0
                shear = min(shear, m * G)
            else:
                self.object_v += acc * h
                self.object_z += self.object_v * h
                if self.object_z < 0.0:
                    self.object_z, self.object_v = 0.0, 0.0
            self.shear = shear
        if self.object_z > 0.002:
            self.lifted = True
        if self.lifted and normal <= 0.0 and self.object_z > 0.001:
            self.dropped = True          # it left the pads in the air: it falls
        self._slide_speed = (self.slide - start_slide) / dt
        a = dt / JITTER_TAU_S
        self._jitter += -a * self._jitter + math.sqrt(2 * a) * self.rng.standard_normal(2)

    def _vacuum(self, dt: float) -> None:
        if self.vacuum_on and self.cup_on_face:
            target = VACUUM_SEALED_PA if VACUUM_FACE.get(self.spec.name, False) else VACUUM_LEAK_PA
            tau = VACUUM_TAU_S
        elif self.vacuum_on:
            target, tau = -2000.0, VACUUM_TAU_S       # open cup: the pump only draws a little
        else:
            target, tau = 0.0, VACUUM_RELEASE_TAU_S
        self.vacuum_pa += (target - self.vacuum_pa) * (1.0 - math.exp(-dt / tau))

    def state(self) -> WorldState:
        return WorldState(self.t, math.degrees(self.servo.angle_rad), actuator.gap_m(self.servo.angle_rad),
                          self.normal, self.gripper_z, self.object_z, self.slide, self._slide_speed,
                          not self.sticking, self.lifted, self.dropped, self.crushed, self.peak_normal,
                          self.vacuum_pa)
