"""Benchmark of the emulator and of the paper's slip detector on randomised lifts (`gripsense bench emulator`).

Measures: stepped-mode speed (simulated seconds per wall second, bare and through the emu://
link), slip-onset-to-compensation latency, detection and false-alarm rates over randomised lifts
at the default parameters, and a sweep of threshold and window length. Ground truth comes from
the physics: a lift "slipped" when the object slid >= 1 mm through the pads after the lift
command, "held" when it slid < 0.2 mm; lifts in between are counted as marginal and left out of
both rates. The detector is the firmware reference (gripsense.slip) replayed on each lift's
forces, which a test shows gives the same decisions as the firmware run itself.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from gripsense.emulator import actuator
from gripsense.emulator.physics import World
from gripsense.emulator.sensors import SensorChain
from gripsense.objects import OBJECTS
from gripsense.protocol import generated as g
from gripsense.slip.detector import determinant_series, pearson_q15, reference_unit
from gripsense.slip.grip import GripCore, pulse_us

SLIPPED_M, HELD_M, ONSET_M = 1e-3, 2e-4, 1e-4
THRESHOLDS = (0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.02, 0.05)
WINDOWS = (4, 8, 16, 32, 64)
DEFAULT_WINDOW = g.CONFIG_PARAMS["correlation_window"].default


@dataclass
class Lift:
    """One randomised lift: what the firmware saw and what the physics did."""

    object: str
    mu: float
    mass_kg: float
    seed: int
    forces_mn: list[list[int]]        # from the contact sample on
    lift_index: int                   # index into forces_mn of the lift command
    slide_after_lift_m: float
    onset_index: int | None           # first sample with >= 0.1 mm of slide after the lift
    events: list[tuple[int, str]]     # (index into forces_mn, kind) of the firmware run
    compensations: int = 0
    servo_move_delay_ms: list[int] = field(default_factory=list)
    carried: bool = False             # still between the jaws, lifted, at the end
    crushed: bool = False

    @property
    def label(self) -> str:
        if self.slide_after_lift_m >= SLIPPED_M:
            return "slipped"
        return "held" if self.slide_after_lift_m < HELD_M else "marginal"


def run_lift(seed: int, compensate: bool = False, config: dict | None = None) -> Lift:
    """Grasp a randomised object, lift it, and record the trial (seeded)."""
    rng = np.random.default_rng(seed)
    name = list(OBJECTS)[int(rng.integers(len(OBJECTS)))]
    spec = OBJECTS[name]
    mu = spec.friction_mu * float(rng.uniform(0.5, 1.3))
    mass = spec.mass_kg * float(rng.uniform(0.6, 1.6))
    world = World(spec, mu=mu, mass_kg=mass, seed=seed)
    chain = SensorChain(seed=seed + 100_000)
    core = GripCore()
    # the host picks the initial grip force (paper: "determined by factor such as the volume"):
    # a contact threshold of 0.4-2.5 N gives loose and firm grips alike, below a quarter of the
    # crush force for the cup (a host that knows the object would not start by crushing it)
    top = 2500 if spec.crush_force_n is None else int(min(2500, spec.crush_force_n * 250))
    core.config.update(closing_speed_cdeg_per_s=6000, max_compensations=8 if compensate else 0,
                       contact_threshold_mn=int(rng.integers(400, top)))
    core.config.update(config or {})
    # the host pre-closes to 8 mm wider than the object (it knows the width from vision)
    width = float(np.max(np.nan_to_num(world_width(world))))
    pre = math.degrees(actuator.angle_for_gap_rad(width + 0.008))
    core.handle("servo_raw", {"pulse_us": 500 + int(pre / 0.09)})
    hold_ms = int(rng.integers(200, 400))
    accel, speed = float(rng.uniform(1.0, 4.0)), float(rng.uniform(0.05, 0.2))
    pulse = None
    t_contact = t_lift = None
    forces, events = [], []
    slide_at_lift = 0.0
    onset = None
    servo_delays, pending_comp = [], None
    end = None
    for t in range(6000):
        if t == 150:
            core.handle("grip_close", {})
        if t_contact is not None and t == t_contact + hold_ms:
            core.handle("grip_lift", {})
            world.start_lift(0.08, speed, accel)
            t_lift = t
            slide_at_lift = world.slide
            end = t + int(1000 * (0.08 / speed + speed / accel)) + 300
        f = world.step(pulse)
        res = core.step(chain.sample(f, 0.0, 0.001))
        pulse = None if res.servo_cdeg is None else pulse_us(res.servo_cdeg)
        for e in res.events:
            if e.kind == g.EventKind.CONTACT and t_contact is None:
                t_contact = t
            if t_contact is not None:
                events.append((t - t_contact, e.kind.name.lower()))
            if e.kind == g.EventKind.COMPENSATION_APPLIED:
                pending_comp = (t, world.servo.angle_rad)
        if pending_comp is not None and world.servo.angle_rad > pending_comp[1] + 1e-6:
            servo_delays.append(t - pending_comp[0])
            pending_comp = None
        if t_contact is not None:
            forces.append(list(res.forces_mn))
        if t_lift is not None and onset is None and world.slide - slide_at_lift >= ONSET_M:
            onset = t - t_contact
        if end is not None and t >= end:
            break
        if t > 1500 and t_contact is None:
            break                                  # no contact: not a lift
    st = world.state()
    return Lift(name, mu, mass, seed, forces, (t_lift - t_contact) if t_lift is not None else -1,
                world.slide - slide_at_lift, onset, events, core.compensations, servo_delays,
                carried=bool(st.lifted and not st.dropped and st.object_z_m > 0.04), crushed=st.crushed)


def world_width(world: World) -> np.ndarray:
    from gripsense.emulator.physics import STRIP_V, width_at
    return width_at(world.spec, world.grasp_h0 + STRIP_V)


def r_series(lift: Lift) -> list[int]:
    """Pearson r (Q15) of every sample after the contact sample against the contact sample."""
    u = reference_unit(lift.forces_mn[0])
    if u is None:
        return []
    return [pearson_q15(u, f) for f in lift.forces_mn[1:]]


def window_determinants(r: list[int], lift_index: int, window: int, ignore_after_lift: int = 3) -> list[tuple[int, int]]:
    """(sample index into forces_mn, determinant) of every determinant the firmware computes (one per
    r value once `window` exist, over the last `window`) that the lift rule does not ignore: the
    firmware is blind for the ignore_after_lift x window samples from the lift command's on."""
    out = []
    for end, d in enumerate(determinant_series(r, window), start=1):   # r[i] belongs to forces_mn[i + 1]
        if d is None or 0 <= lift_index <= end < lift_index + ignore_after_lift * window:
            continue
        out.append((end, d))
    return out


def detections(r: list[int], lift_index: int, window: int, threshold_micro: int,
               ignore_after_lift: int = 3) -> list[int]:
    """Sample indices (into forces_mn) of the determinants above threshold, with the lift rule."""
    return [t for t, d in window_determinants(r, lift_index, window, ignore_after_lift) if d > threshold_micro]


@dataclass
class Report:
    lifts: int
    labels: dict
    speed_sim_s_per_wall_s: float
    speed_link_sim_s_per_wall_s: float
    speed_sim_s_per_cpu_s: float
    detection_rate: float
    false_alarm_rate: float
    latency_ms: dict
    servo_response_ms: dict
    sweep: list[dict]
    by_object: dict
    ignore_after_lift: list[dict] = field(default_factory=list)
    holdoff: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def measure_speed(seconds: float = 5.0) -> tuple[float, float]:
    """Simulated seconds per wall second (bare board; through GripperLink over emu://) and per CPU second.

    A bottle is closed on, held and lifted (slipping, compensated) with telemetry at 100 Hz. Wall
    figures depend on what else the machine runs; the CPU figure much less.
    """
    from gripsense.emulator.board import BoardOptions, EmulatedBoard
    from gripsense.protocol.link import GripperLink
    board = EmulatedBoard(BoardOptions(object="bottle", seed=1))
    board.core.handle("config_set", {"param": g.ConfigParam.CLOSING_SPEED_CDEG_PER_S, "value": 6000})
    board.core.handle("grip_close", {})
    t0, c0 = time.perf_counter(), time.process_time()
    board.step(int(seconds * 500))
    board.core.handle("grip_lift", {})
    board.world.start_lift()
    board.step(int(seconds * 500))
    bare = seconds / (time.perf_counter() - t0)
    cpu = seconds / (time.process_time() - c0)
    with GripperLink.open("emu://?object=bottle&seed=1") as link:
        link.config_set("closing_speed_cdeg_per_s", 6000)
        link.grip_close()
        t0 = time.perf_counter()
        link.port.advance(seconds / 2)
        link.grip_lift()                       # the same workload as above: the world lifts
        link.port.advance(seconds / 2)
        while link.port.board.output_waiting:
            time.sleep(0.001)
        linked = seconds / (time.perf_counter() - t0)
    return bare, linked, cpu


def _stats(values) -> dict:
    if not values:
        return {"n": 0}
    a = np.asarray(values, float)
    return {"n": int(a.size), "median": float(np.median(a)), "p90": float(np.percentile(a, 90)),
            "max": float(a.max()), "mean": float(a.mean())}


def run(lifts: int = 200, seed: int = 0, progress=None, holdoff_lifts: int = 30) -> tuple[Report, list[Lift]]:
    """The whole benchmark; `progress(i, n)` is called after each lift."""
    bare, linked, cpu = measure_speed()
    trials = []
    for i in range(lifts):
        trials.append(run_lift(seed * 1_000_003 + i))
        if progress:
            progress(i + 1, lifts)
    trials = [t for t in trials if t.lift_index >= 0]
    labels = {k: sum(t.label == k for t in trials) for k in ("slipped", "held", "marginal")}
    series = [r_series(t) for t in trials]
    sweep = []
    default = None
    for window in WINDOWS:
        dets = [window_determinants(r, t.lift_index, window) for r, t in zip(series, trials)]
        for thr in THRESHOLDS:
            det = [[i for i, d in dd if d > thr * 1e6] for dd in dets]
            hit = [bool([d for d in dd if d > t.lift_index]) for dd, t in zip(det, trials)]
            slipped = [h for h, t in zip(hit, trials) if t.label == "slipped"]
            held = [h for h, t in zip(hit, trials) if t.label == "held"]
            row = {"window": window, "threshold": thr,
                   "detection_rate": sum(slipped) / max(1, len(slipped)),
                   "false_alarm_rate": sum(held) / max(1, len(held))}
            lat = [next(d for d in dd if d > t.lift_index) - t.onset_index
                   for dd, t, h in zip(det, trials, hit) if h and t.label == "slipped" and t.onset_index is not None]
            row["latency_ms_median"] = float(np.median(lat)) if lat else None
            sweep.append(row)
            if window == DEFAULT_WINDOW and thr == 0.005:
                default = (row, lat)
    by_object = {}
    for name in OBJECTS:
        sub = [t for t in trials if t.object == name]
        by_object[name] = {k: sum(t.label == k for t in sub) for k in ("slipped", "held", "marginal")}
    # servo response: a few compensated lifts of slipping objects, to time command -> jaw motion
    servo = []
    for t in [t for t in trials if t.label == "slipped"][:20]:
        servo += run_lift(t.seed, compensate=True).servo_move_delay_ms
    row, lat = default
    report = Report(len(trials), labels, bare, linked, cpu, row["detection_rate"], row["false_alarm_rate"],
                    _stats(lat), _stats(servo), sweep, by_object)
    report.ignore_after_lift = ignore_rule(trials, series)
    report.holdoff = holdoff_rule(trials, holdoff_lifts)
    return report, trials


def ignore_rule(trials: list[Lift], series: list[list[int]]) -> list[dict]:
    """The paper's ignore-after-lift rule at 0.005 and the default window: what ignoring 0..6 determinants costs and buys."""
    out = []
    for ignore in (0, 1, 2, 3, 4, 6):
        det = [[i for i, d in window_determinants(r, t.lift_index, DEFAULT_WINDOW, ignore) if d > 5000 and i > t.lift_index]
               for r, t in zip(series, trials)]
        slipped = [bool(d) for d, t in zip(det, trials) if t.label == "slipped"]
        held = [bool(d) for d, t in zip(det, trials) if t.label == "held"]
        lat = [d[0] - t.onset_index for d, t in zip(det, trials) if d and t.label == "slipped" and t.onset_index]
        out.append({"ignore_after_lift": ignore, "detection_rate": sum(slipped) / max(1, len(slipped)),
                    "false_alarm_rate": sum(held) / max(1, len(held)),
                    "latency_ms_median": float(np.median(lat)) if lat else None})
    return out


def holdoff_rule(trials: list[Lift], n: int) -> list[dict]:
    """Compensated re-runs of the first n slipping lifts with hold-offs 0, 200 and 1500 ms."""
    chosen = [t for t in trials if t.label == "slipped"][:n]
    out = []
    for holdoff in (0, 200, 1500):
        runs = [run_lift(t.seed, compensate=True, config={"holdoff_after_compensation_ms": holdoff,
                                                           "max_compensations": 50}) for t in chosen]
        out.append({"holdoff_ms": holdoff, "lifts": len(runs),
                    "mean_compensations": float(np.mean([r.compensations for r in runs])) if runs else 0.0,
                    "carried": sum(r.carried for r in runs), "crushed": sum(r.crushed for r in runs),
                    "mean_slide_mm": float(np.mean([r.slide_after_lift_m for r in runs]) * 1000) if runs else 0.0})
    return out


def plot(report: Report, out) -> None:
    """Detection and false-alarm rates against the threshold, one line per window length."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for window in WINDOWS:
        rows = [r for r in report.sweep if r["window"] == window]
        thr = [r["threshold"] for r in rows]
        axes[0].plot(thr, [r["detection_rate"] for r in rows], "o-", label=f"N={window} ({window} ms)")
        axes[1].plot(thr, [r["false_alarm_rate"] for r in rows], "o-", label=f"N={window}")
        axes[2].plot([r["false_alarm_rate"] for r in rows], [r["detection_rate"] for r in rows], "o-",
                     label=f"N={window}")
    for ax in axes[:2]:
        ax.axvline(0.005, color="tab:red", ls="--", lw=1, label="paper 0.005")
        ax.set_xscale("log")
        ax.set_xlabel("slip threshold")
        ax.set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("detection rate (slipped lifts)")
    axes[1].set_ylabel("false-alarm rate (held lifts)")
    axes[2].set_xlabel("false-alarm rate")
    axes[2].set_ylabel("detection rate")
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.suptitle(f"slip detector over {report.lifts} randomised lifts "
                 f"({report.labels['slipped']} slipped, {report.labels['held']} held)")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
