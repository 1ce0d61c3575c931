"""The cell file: one TOML describing arm, tools, workspace, camera, calibrations and thresholds.

`load_cell(path)` parses and validates it; every error names the file, the key and what is
allowed. Sections and keys are documented in gripsense/data/cell.example.toml, which also
supplies the defaults of every key a file leaves out.
"""

from __future__ import annotations

import ipaddress
import math
import os
import re
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from gripsense.errors import ConfigError


@dataclass(frozen=True)
class ToolConfig:
    name: str
    tcp_offset_m: tuple[float, float, float]
    tcp_rpy_deg: tuple[float, float, float]
    mass_kg: float
    center_of_gravity_m: tuple[float, float, float]

    def tcp_pose(self):
        """The TCP in the flange frame as a Pose."""
        from gripsense.arm.pose import Pose
        return Pose.from_rpy_deg(self.tcp_offset_m, self.tcp_rpy_deg)


@dataclass(frozen=True)
class ArmConfig:
    driver: str
    address: str
    speed_m_s: float
    accel_m_s2: float
    joint_speed_deg_s: float
    joint_accel_deg_s2: float
    initial_joints_deg: tuple[float, ...]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in the base frame (metres)."""
    x_m: tuple[float, float]
    y_m: tuple[float, float]
    z_m: tuple[float, float] = (-math.inf, math.inf)

    def contains(self, point_m, tol_m: float = 1e-9) -> bool:
        p = np.asarray(point_m, dtype=float)
        return all(lo - tol_m <= v <= hi + tol_m for v, (lo, hi) in zip(p, (self.x_m, self.y_m, self.z_m)))

    def violation(self, point_m, tol_m: float = 1e-9) -> str | None:
        """Which bound the point breaks, as text; None when inside."""
        p = np.asarray(point_m, dtype=float)
        for axis, v, (lo, hi) in zip("xyz", p, (self.x_m, self.y_m, self.z_m)):
            if v < lo - tol_m:
                return f"{axis} = {v:.3f} m is below the minimum {lo:.3f} m"
            if v > hi + tol_m:
                return f"{axis} = {v:.3f} m is above the maximum {hi:.3f} m"
        return None

    @property
    def centre_m(self) -> np.ndarray:
        return np.array([(self.x_m[0] + self.x_m[1]) / 2, (self.y_m[0] + self.y_m[1]) / 2,
                         (self.z_m[0] + self.z_m[1]) / 2 if math.isfinite(self.z_m[0]) else 0.0])


@dataclass(frozen=True)
class WorkspaceConfig(Box):
    table_clearance_m: float = 0.005
    flange_clearance_m: float = 0.06


@dataclass(frozen=True)
class PlaceConfig:
    position_m: tuple[float, float, float]
    release_clearance_m: float
    more_positions_m: tuple[tuple[float, float, float], ...] = ()   # `clear` only: more place areas' centres


@dataclass(frozen=True)
class MotionConfig:
    waypoint_height_m: float
    pregrasp_offset_m: float
    lift_height_m: float
    transfer_height_m: float
    retreat_offset_m: float
    slow_speed_m_s: float
    segment_step_m: float
    # How much of each slow straight step goes at slow_speed_m_s, the rest at [arm] speed_m_s
    # (motion.planner.step_moves); math.inf: the whole step slowly.
    approach_slow_m: float = math.inf
    lift_slow_m: float = math.inf
    setdown_slow_m: float = math.inf
    retreat_slow_m: float = math.inf


@dataclass(frozen=True)
class VacuumConfig:
    approach_speed_m_s: float
    approach_start_m: float
    max_extra_depth_m: float
    poll_s: float
    seal_kpa: float


@dataclass(frozen=True)
class CameraConfig:
    driver: str                  # "sim", "realsense" (live D435i) or "recording" (a bench dry run)
    serial: str
    width: int
    height: int
    fps: int
    filters: Any = None          # gripsense.camera.RealSenseFilters
    recording: Path | None = None
    warmup_frames: int = 30


@dataclass(frozen=True)
class GripperConfig:
    driver: str
    port: str
    max_grip_force_n: float = 20.0              # summed over the eight FSRs (firmware max_grip_force_mn)
    open_container_max_force_n: float = 4.5     # the same limit for thin-walled open containers (cups)
    first_grip_threshold_n: float = 0.4         # the first close stops at a sensor this high (not containers)
    open_width_m: float = 0.100                 # full opening, pad to pad
    jaw_clearance_m: float = 0.005              # each jaw passes the object by this much
    compensation_holdoff_s: float = 1.5         # slip decisions ignored after a compensation (the board's
                                                # holdoff_after_compensation_ms; the paper's 1.5 s)

    def jaw(self):
        """The jaw as the grasp planner sees it (grasp.fit.JawGeometry)."""
        from gripsense.grasp.fit import JawGeometry
        return JawGeometry(opening_m=self.open_width_m, clearance_m=self.jaw_clearance_m)


@dataclass(frozen=True)
class CalibrationFiles:
    """Paths to calibration files, resolved against the cell file's folder; None = not set."""
    hand_eye: Path | None
    fsr: Path | None
    servo: Path | None


@dataclass(frozen=True)
class ThresholdsConfig:
    contact_threshold_n: float
    slip_threshold: float
    suction_diameter_m: float
    suction_safety_factor: float


@dataclass(frozen=True)
class CellConfig:
    arm: ArmConfig
    tools: dict[str, ToolConfig]
    workspace: WorkspaceConfig
    pick_area: Box
    place: PlaceConfig
    motion: MotionConfig
    vacuum: VacuumConfig
    camera: CameraConfig
    gripper: GripperConfig
    calibration: CalibrationFiles
    thresholds: ThresholdsConfig
    source: str = field(default="<defaults>")

    def tool(self, name: str) -> ToolConfig:
        if name not in self.tools:
            raise ConfigError(f"{self.source}: no tool {name!r} in [tools]; defined: {', '.join(sorted(self.tools))}")
        return self.tools[name]


# --- validation helpers -------------------------------------------------------------------------

class _Section:
    """Reads keys of one table, remembering which were used so that unknown keys are reported."""

    def __init__(self, source: str, name: str, table: dict, defaults: dict):
        self.source, self.name, self.table, self.defaults = source, name, table, defaults
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: [{name}] must be a table, got {type(table).__name__}")
        unknown = sorted(set(table) - set(defaults))
        if unknown:
            raise ConfigError(f"{source}: [{name}] has unknown key {unknown[0]!r}; allowed: {', '.join(sorted(defaults))}")

    def where(self, key: str) -> str:
        return f"{self.source}: [{self.name}] {key}"

    def raw(self, key: str) -> Any:
        return self.table.get(key, self.defaults[key])

    def number(self, key: str, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False) -> float:
        v = self.raw(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{self.where(key)}: expected a number, got {v!r}")
        if v < lo or v > hi or (lo_open and v == lo):
            lo_txt = f"> {lo}" if lo_open else f">= {lo}"
            raise ConfigError(f"{self.where(key)}: {v} is out of range; allowed {lo_txt} and <= {hi}")
        return float(v)

    def integer(self, key: str, lo: int, hi: int) -> int:
        v = self.raw(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{self.where(key)}: expected an integer in [{lo}, {hi}], got {v!r}")
        return v

    def text(self, key: str, choices: tuple[str, ...] | None = None) -> str:
        v = self.raw(key)
        if not isinstance(v, str):
            raise ConfigError(f"{self.where(key)}: expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise ConfigError(f"{self.where(key)}: {v!r} is not allowed; use one of {', '.join(map(repr, choices))}")
        return v

    def vector(self, key: str, n: int, lo: float = -math.inf, hi: float = math.inf) -> tuple[float, ...]:
        v = self.raw(key)
        ok = isinstance(v, list) and len(v) == n and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
        if not ok:
            raise ConfigError(f"{self.where(key)}: expected a list of {n} numbers, got {v!r}")
        if any(x < lo or x > hi for x in v):
            raise ConfigError(f"{self.where(key)}: {v} has a value outside [{lo}, {hi}]")
        return tuple(float(x) for x in v)

    def interval(self, key: str) -> tuple[float, float]:
        lo, hi = self.vector(key, 2)
        if not lo < hi:
            raise ConfigError(f"{self.where(key)}: expected [min, max] with min < max, got {[lo, hi]}")
        return lo, hi


def _positions(s: _Section, key: str) -> tuple[tuple[float, float, float], ...]:
    """A list of [x, y, z] positions (metres, base frame); [] for none."""
    v = s.raw(key)
    if not isinstance(v, list) or not all(isinstance(p, list) and len(p) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in p) for p in v):
        raise ConfigError(f"{s.where(key)}: expected a list of [x, y, z] positions in metres, e.g. "
                          f"[[0.22, -0.22, 0.0]], or [] for none; got {v!r}")
    return tuple(tuple(float(x) for x in p) for p in v)


SLOW_PART_KEYS = ("approach_slow_m", "lift_slow_m", "setdown_slow_m", "retreat_slow_m")
SLOW_PART_MAX_M = 0.5


def _slow_part_m(s: _Section, key: str) -> float:
    """A [motion] *_slow_m key: a length in metres, or inf (TOML's `inf`) for the whole move slowly."""
    v = s.raw(key)
    if isinstance(v, float) and v == math.inf:
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= SLOW_PART_MAX_M:
        raise ConfigError(f"{s.where(key)}: expected a length in metres from 0 to {SLOW_PART_MAX_M} (how much of the move "
                          f"goes at slow_speed_m_s) or inf (all of it), got {v!r}")
    return float(v)


def _defaults() -> dict:
    text = resources.files("gripsense").joinpath("data/cell.example.toml").read_text()
    return tomllib.loads(text)


def _section(source: str, data: dict, defaults: dict, name: str) -> _Section:
    return _Section(source, name, data.get(name, {}), defaults[name])


# An IPv4 literal or an RFC 1123 host name: the xArm SDK speaks to the controller over IPv4 only.
_HOST_LABEL = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")


def _check_controller_address(where: str, address: str) -> None:
    """Refuse what the SDK would misread as a serial port (an IPv6 literal, a path, an empty string)."""
    text = address.strip()
    if not text:
        raise ConfigError(f"{where}: driver 'xarm' needs the controller's IPv4 address or host name")
    try:
        ip = ipaddress.ip_address(text)
    except ValueError:
        ip = None
    if ip is not None and ip.version != 4:
        raise ConfigError(f"{where}: {text!r} is IPv6; the xArm SDK reaches the controller over IPv4 only: "
                          "give its IPv4 address")
    if ip is None and (len(text) > 253 or not all(_HOST_LABEL.match(label) for label in text.rstrip(".").split("."))):
        raise ConfigError(f"{where}: {text!r} is neither an IPv4 address nor a host name; "
                          "give the controller's IPv4 address, e.g. 192.168.1.185")


def _camera_filters(s: _Section, defaults: dict):
    """[camera.filters] as RealSenseFilters: decimation 1-8, spatial/temporal true/false, hole_filling by name."""
    from gripsense.camera.realsense import HOLE_FILLING, RealSenseFilters
    f = _Section(s.source, "camera.filters", s.raw("filters"), defaults["filters"])
    for key in ("spatial", "temporal"):
        if not isinstance(f.raw(key), bool):
            raise ConfigError(f"{f.where(key)}: expected true or false, got {f.raw(key)!r}")
    fill = f.text("hole_filling", ("off",) + HOLE_FILLING)
    return RealSenseFilters(decimation=f.integer("decimation", 1, 8), spatial=f.raw("spatial"),
                            temporal=f.raw("temporal"),
                            hole_filling=None if fill == "off" else HOLE_FILLING.index(fill))


def _camera(s: _Section, defaults: dict, base: Path) -> CameraConfig:
    """[camera]: a live D435i's mode must be one it offers; a recording must exist (path relative to the cell)."""
    from gripsense.camera.realsense import check_mode
    camera = CameraConfig(driver=s.text("driver", ("sim", "realsense", "recording")), serial=s.text("serial"),
                          width=s.integer("width", 16, 4096), height=s.integer("height", 16, 4096),
                          fps=s.integer("fps", 1, 120), filters=_camera_filters(s, defaults),
                          recording=(base / s.text("recording")) if s.text("recording") else None,
                          warmup_frames=s.integer("warmup_frames", 0, 600))
    problem = check_mode(camera.width, camera.height, camera.fps) if camera.driver == "realsense" else None
    if problem:
        raise ConfigError(f"{s.where('width/height/fps')}: {problem}")
    if camera.driver == "recording" and (camera.recording is None or not camera.recording.is_file()):
        raise ConfigError(f"{s.where('recording')}: driver 'recording' needs an existing .bag/.db3 file (path relative "
                          f"to the cell file), got {str(camera.recording or '') or 'nothing'!r}")
    return camera


def parse_cell(data: dict, source: str = "<cell>", base_dir: Path | None = None) -> CellConfig:
    """Validate a parsed cell table (as from tomllib) into a CellConfig."""
    defaults = _defaults()
    unknown = sorted(set(data) - set(defaults))
    if unknown:
        raise ConfigError(f"{source}: unknown section [{unknown[0]}]; allowed: {', '.join(sorted(defaults))}")
    sec = lambda name: _section(source, data, defaults, name)  # noqa: E731

    s = sec("arm")
    arm = ArmConfig(
        driver=s.text("driver", ("sim", "xarm")), address=s.text("address"),
        speed_m_s=s.number("speed_m_s", 0.0, 0.5, lo_open=True),
        accel_m_s2=s.number("accel_m_s2", 0.0, 10.0, lo_open=True),
        joint_speed_deg_s=s.number("joint_speed_deg_s", 0.0, 180.0, lo_open=True),
        joint_accel_deg_s2=s.number("joint_accel_deg_s2", 0.0, 1145.0, lo_open=True),
        initial_joints_deg=s.vector("initial_joints_deg", 6, -360.0, 360.0))
    if arm.driver == "xarm":
        _check_controller_address(s.where("address"), arm.address)

    tools_table = data.get("tools", defaults["tools"])
    if not isinstance(tools_table, dict) or not tools_table:
        raise ConfigError(f"{source}: [tools] must define at least one tool table such as [tools.parallel]")
    tools = {}
    for name, table in tools_table.items():
        # A known tool takes its own example values as defaults; a new one those of the parallel jaw.
        t = _Section(source, f"tools.{name}", table, defaults["tools"].get(name, defaults["tools"]["parallel"]))
        tools[name] = ToolConfig(
            name=name, tcp_offset_m=t.vector("tcp_offset_m", 3, -0.5, 0.5),
            tcp_rpy_deg=t.vector("tcp_rpy_deg", 3, -360.0, 360.0),
            mass_kg=t.number("mass_kg", 0.0, 1.0), center_of_gravity_m=t.vector("center_of_gravity_m", 3, -0.5, 0.5))

    s = sec("workspace")
    workspace = WorkspaceConfig(x_m=s.interval("x_m"), y_m=s.interval("y_m"), z_m=s.interval("z_m"),
                                table_clearance_m=s.number("table_clearance_m", 0.0, 0.2),
                                flange_clearance_m=s.number("flange_clearance_m", 0.0, 0.3))
    if workspace.z_m[0] < 0.0:
        raise ConfigError(f"{s.where('z_m')}: the minimum {workspace.z_m[0]} is below the table (z = 0); use >= 0")

    s = sec("pick_area")
    pick_area = Box(x_m=s.interval("x_m"), y_m=s.interval("y_m"))
    for key, (lo, hi), (wlo, whi) in (("x_m", pick_area.x_m, workspace.x_m), ("y_m", pick_area.y_m, workspace.y_m)):
        if lo < wlo or hi > whi:
            raise ConfigError(f"{s.where(key)}: {[lo, hi]} reaches outside the workspace {[wlo, whi]}; shrink it or widen [workspace] {key}")

    s = sec("place")
    place = PlaceConfig(position_m=s.vector("position_m", 3), release_clearance_m=s.number("release_clearance_m", 0.0, 0.1),
                        more_positions_m=_positions(s, "more_positions_m"))
    for key, positions in (("position_m", [place.position_m]), ("more_positions_m", place.more_positions_m)):
        for position in positions:
            if not Box(workspace.x_m, workspace.y_m).contains(position[:2] + (0.0,)):
                raise ConfigError(f"{s.where(key)}: {list(position)} is outside the workspace box")

    s = sec("motion")
    motion = MotionConfig(
        waypoint_height_m=s.number("waypoint_height_m", 0.0, 0.5), pregrasp_offset_m=s.number("pregrasp_offset_m", 0.0, 0.3),
        lift_height_m=s.number("lift_height_m", 0.0, 0.4), transfer_height_m=s.number("transfer_height_m", 0.0, 0.5),
        retreat_offset_m=s.number("retreat_offset_m", 0.0, 0.3),
        slow_speed_m_s=s.number("slow_speed_m_s", 0.0, 0.5, lo_open=True),
        segment_step_m=s.number("segment_step_m", 0.001, 0.1),
        **{key: _slow_part_m(s, key) for key in SLOW_PART_KEYS})

    s = sec("vacuum")
    vacuum = VacuumConfig(approach_speed_m_s=s.number("approach_speed_m_s", 0.0, 0.1, lo_open=True),
                          approach_start_m=s.number("approach_start_m", 0.0, 0.3),
                          max_extra_depth_m=s.number("max_extra_depth_m", 0.0, 0.1),
                          poll_s=s.number("poll_s", 0.001, 1.0), seal_kpa=s.number("seal_kpa", -100.0, 0.0))

    camera = _camera(sec("camera"), defaults["camera"], base_dir or Path.cwd())

    s = gripper_sec = sec("gripper")
    gripper = GripperConfig(driver=s.text("driver", ("emulator", "serial")), port=s.text("port"),
                            max_grip_force_n=s.number("max_grip_force_n", 0.5, 80.0),
                            open_container_max_force_n=s.number("open_container_max_force_n", 0.5, 80.0),
                            first_grip_threshold_n=s.number("first_grip_threshold_n", 0.05, 5.0),
                            open_width_m=s.number("open_width_m", 0.01, 0.5, lo_open=True),
                            jaw_clearance_m=s.number("jaw_clearance_m", 0.0, 0.05),
                            compensation_holdoff_s=s.number("compensation_holdoff_s", 0.0, 10.0))
    if 2 * gripper.jaw_clearance_m >= gripper.open_width_m:
        raise ConfigError(f"{s.where('jaw_clearance_m')}: twice the clearance ({2 * gripper.jaw_clearance_m} m) must be "
                          f"less than open_width_m ({gripper.open_width_m} m)")
    if gripper.driver == "serial" and not gripper.port:
        raise ConfigError(f"{s.where('port')}: driver 'serial' needs the gripper board's serial port, e.g. '/dev/ttyACM0'")

    s = sec("calibration")
    base = base_dir or Path.cwd()
    paths = {}
    for key in ("hand_eye", "fsr", "servo"):
        text = s.text(key)
        paths[key] = (base / text) if text else None
        if paths[key] is not None and paths[key].is_dir():
            raise ConfigError(f"{s.where(key)}: {paths[key]} is a directory, not a calibration file; "
                              f"give the file's path (relative to the cell file) or leave {key} empty")
    calibration = CalibrationFiles(**paths)

    s = sec("thresholds")
    # the board takes contact_threshold_mn in [50, 5000] and below its force limit (protocol/MESSAGES.md)
    thresholds = ThresholdsConfig(contact_threshold_n=s.number("contact_threshold_n", 0.05, 5.0),
                                  slip_threshold=s.number("slip_threshold", 0.0, 1.0, lo_open=True),
                                  suction_diameter_m=s.number("suction_diameter_m", 0.0, 0.2, lo_open=True),
                                  suction_safety_factor=s.number("suction_safety_factor", 1.0, 10.0))
    limit_n = min(gripper.max_grip_force_n, gripper.open_container_max_force_n)
    if thresholds.contact_threshold_n >= limit_n:
        raise ConfigError(f"{s.where('contact_threshold_n')}: {thresholds.contact_threshold_n} N must be below the "
                          f"gripper's force limits ({limit_n} N); lower it or raise [gripper] max_grip_force_n")
    if not thresholds.contact_threshold_n <= gripper.first_grip_threshold_n < gripper.max_grip_force_n:
        raise ConfigError(f"{gripper_sec.where('first_grip_threshold_n')}: {gripper.first_grip_threshold_n} N must lie from "
                          f"[thresholds] contact_threshold_n ({thresholds.contact_threshold_n} N) up to below "
                          f"max_grip_force_n ({gripper.max_grip_force_n} N); set it in that range")

    return CellConfig(arm=arm, tools=tools, workspace=workspace, pick_area=pick_area, place=place, motion=motion,
                      vacuum=vacuum, camera=camera, gripper=gripper, calibration=calibration,
                      thresholds=thresholds, source=source)


CELL_ENV = "GRIPSENSE_CELL"
LOCAL_CELL = "cell.toml"


def find_cell(explicit: str | None) -> tuple[str | None, str]:
    """The cell file a command uses when --cell is left out, and where that choice came from.

    --cell first, then $GRIPSENSE_CELL, then ./cell.toml; None means the packaged example."""
    if explicit:
        return explicit, "--cell"
    env = os.environ.get(CELL_ENV, "").strip()
    if env:
        return env, f"${CELL_ENV}"
    if Path(LOCAL_CELL).is_file():
        return LOCAL_CELL, f"./{LOCAL_CELL}"
    return None, "the packaged example"


def load_cell(path: str | Path | None = None) -> CellConfig:
    """Load and validate a cell file; None loads the packaged example (simulated arm and camera)."""
    if path is None:
        return parse_cell(_defaults(), source="cell.example.toml",
                          base_dir=Path(str(resources.files("gripsense").joinpath("data"))))
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{p}: cell file not found; copy gripsense/data/cell.example.toml "
                          "(`gripsense config example > cell.toml`) and edit it") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory, not a cell file; give the path of a .toml cell file") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the cell file ({exc.strerror})") from None
    if b"\x00" in raw:
        raise ConfigError(f"{p}: binary content, not a TOML cell file; "
                          "give a text cell file (`gripsense config example > cell.toml`)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not valid UTF-8 (byte {exc.start}); save the cell file as UTF-8 text") from None
    if not text.strip():
        raise ConfigError(f"{p}: the cell file is empty; fill it in from the example "
                          "(`gripsense config example > cell.toml`) or leave out --cell to use the example")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({' '.join(str(exc).split())}); fix the syntax at that line") from None
    except RecursionError:
        raise ConfigError(f"{p}: nested too deeply to parse (arrays or tables inside one another); "
                          "flatten the nesting, a cell file needs at most two levels") from None
    if not data:
        raise ConfigError(f"{p}: the cell file sets nothing (only comments); fill it in from the example "
                          "(`gripsense config example > cell.toml`) or leave out --cell to use the example")
    return parse_cell(data, source=str(p), base_dir=p.resolve().parent)


def example_cell_text() -> str:
    return resources.files("gripsense").joinpath("data/cell.example.toml").read_text()


def config_summary(cell: CellConfig) -> dict:
    """The cell as plain JSON-able data (for `gripsense config check --json`)."""
    def plain(v):
        if hasattr(v, "__dataclass_fields__"):
            return {f.name: plain(getattr(v, f.name)) for f in fields(v)}
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        if isinstance(v, Path):
            return str(v)
        return v
    return plain(cell)
