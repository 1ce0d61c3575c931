"""The live RealSense D435i (and its .bag / .db3 recordings) through pyrealsense2, depth aligned to colour.

Colour and depth stream at 640x480, 30 fps by default; depth is aligned to the colour image,
converted to metres with the device's own depth scale, and optionally passed through
librealsense's post-processing filters. pyrealsense2 is imported only when a camera opens.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripsense.camera.base import Camera
from gripsense.camera.frame import Frame, Intrinsics
from gripsense.camera.recording_reader import RecordingReader
from gripsense.errors import HardwareError, InputError


@dataclass(frozen=True)
class RealSenseFilters:
    """librealsense post-processing, applied in Intel's recommended order. Off by default:

    decimation (magnitude 2-8 shrinks depth and colour together), spatial (edge-preserving
    smoothing), temporal (averages over frames; needs a still scene), hole filling (mode 1:
    farthest of the neighbours, which does not invent foreground).
    """

    decimation: int = 1
    spatial: bool = False
    temporal: bool = False
    hole_filling: int | None = None

    def __post_init__(self):
        if self.decimation not in range(1, 9):
            raise InputError(f"decimation magnitude {self.decimation} is invalid: use 1 (off) to 8")
        if self.hole_filling is not None and self.hole_filling not in (0, 1, 2):
            raise InputError(f"hole_filling mode {self.hole_filling} is invalid: use 0, 1 or 2 (or leave it off)")


def _import_rs():
    try:
        import pyrealsense2 as rs
    except ImportError as exc:  # the wheel loads libusb-1.0 at import time
        raise HardwareError(f"pyrealsense2 cannot be imported ({exc}): pip install pyrealsense2 and "
                            "apt-get install libusb-1.0-0") from None
    return rs


class RealSenseCamera(Camera):
    """A connected D435i (optionally by serial number) or, with `bag`, a recording of one."""

    def __init__(self, serial: str | None = None, bag: str | Path | None = None, width: int = 640,
                 height: int = 480, fps: int = 30, filters: RealSenseFilters = RealSenseFilters(),
                 timeout_s: float = 5.0, loop: bool = False):
        rs = _import_rs()
        self._rs = rs
        self.filters = filters
        self._timeout_ms = int(timeout_s * 1000)
        self._bag = bag
        self._recording = None
        self._pipeline = None
        if bag is not None:
            path = Path(bag)
            if not path.is_file():
                raise InputError(f"RealSense recording {path} does not exist: give the path of a .bag file")
            self._recording = RecordingReader(rs, path)
            self._started = True
            device = self._recording.device
            colour_profile, depth_profile = self._recording.colour_profile, self._recording.depth_profile
        else:
            # Asking the context first answers "no camera" at once; pipeline.start would
            # spend seconds searching before saying the same.
            if len(rs.context().query_devices()) == 0:
                raise HardwareError("no RealSense camera connected: plug the D435i into a USB 3 port "
                                    "(or use a recording or the synthetic camera)")
            self._pipeline = rs.pipeline()
            config = rs.config()
            if serial:
                config.enable_device(serial)
            config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
            config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
            try:
                profile = self._pipeline.start(config)
            except RuntimeError as exc:
                raise self._start_error(exc, serial) from None
            self._started = True
            device = profile.get_device()
            colour_profile = profile.get_stream(rs.stream.color).as_video_stream_profile()
            depth_profile = profile.get_stream(rs.stream.depth).as_video_stream_profile()
        self._loop = loop
        self.depth_scale_m = float(device.first_depth_sensor().get_depth_scale())
        colour = colour_profile.get_intrinsics()
        self._intrinsics = Intrinsics(colour.width, colour.height, colour.fx, colour.fy,
                                      colour.ppx, colour.ppy, tuple(float(c) for c in colour.coeffs))
        self._align = rs.align(rs.stream.color)
        d = depth_profile.get_intrinsics()
        try:
            ext = depth_profile.get_extrinsics_to(colour_profile)
            same_view = (np.allclose(ext.rotation, np.eye(3).ravel()) and np.allclose(ext.translation, 0)
                         and (d.width, d.height, d.fx, d.fy, d.ppx, d.ppy) ==
                         (colour.width, colour.height, colour.fx, colour.fy, colour.ppx, colour.ppy))
        except RuntimeError:
            same_view = False
        if same_view:
            # Depth recorded already aligned (e.g. by camera.recording): aligning again would
            # only punch rounding holes into it.
            self._align = None
        self._filters = []
        if filters.spatial:
            self._filters.append(rs.spatial_filter())
        if filters.temporal:
            self._filters.append(rs.temporal_filter())
        if filters.hole_filling is not None:
            f = rs.hole_filling_filter()
            f.set_option(rs.option.holes_fill, filters.hole_filling)
            self._filters.append(f)
        self._decimate = None
        if filters.decimation > 1:
            self._decimate = rs.decimation_filter()
            self._decimate.set_option(rs.option.filter_magnitude, filters.decimation)

    @staticmethod
    def _start_error(exc: RuntimeError, serial) -> Exception:
        text = str(exc)
        if "No device connected" in text:
            return HardwareError("no RealSense camera connected: plug the D435i into a USB 3 port "
                                 "(or use a recording or the synthetic camera)")
        if serial and "Failed to resolve request" in text:
            return HardwareError(f"no RealSense camera with serial {serial} supports 640x480 colour and depth: "
                                 "check the serial with rs-enumerate-devices")
        return HardwareError(f"RealSense camera failed to start ({text}): replug it and check rs-enumerate-devices")

    @property
    def intrinsics(self) -> Intrinsics:
        return self._intrinsics

    def capture(self) -> Frame:
        rs = self._rs
        if self._recording is not None:
            frames = self._next_recorded()
        else:
            try:
                frames = self._pipeline.wait_for_frames(self._timeout_ms)
            except RuntimeError as exc:
                raise HardwareError(f"RealSense stopped delivering frames ({exc}): check the USB 3 cable and power") from None
        aligned = self._align.process(frames) if self._align is not None else frames
        depth, colour = aligned.get_depth_frame(), aligned.get_color_frame()
        if not depth or not colour:
            raise HardwareError("RealSense frame set lacks depth or colour: enable both streams")
        for f in self._filters:
            depth = f.process(depth)
        intr = self._intrinsics
        colour_rgb = np.asanyarray(colour.get_data()).copy()
        if self._decimate is not None:
            import cv2

            depth = self._decimate.process(depth)
            h, w = np.asanyarray(depth.get_data()).shape
            colour_rgb = cv2.resize(colour_rgb, (w, h), interpolation=cv2.INTER_AREA)
            intr = intr.scaled(w, h)
        depth_m = np.asanyarray(depth.get_data()).astype(np.float32) * np.float32(self.depth_scale_m)
        if colour_rgb.shape[:2] != depth_m.shape:
            raise HardwareError(f"RealSense colour {colour_rgb.shape[:2]} and depth {depth_m.shape} differ after "
                                "alignment: use the same resolution for both streams")
        if colour_rgb.ndim == 2 or colour_rgb.shape[2] != 3:
            raise HardwareError("RealSense colour stream is not RGB8: record or stream colour as rgb8")
        return Frame(colour_rgb, depth_m, intr, timestamp_s=frames.get_timestamp() / 1000.0)

    def _next_recorded(self):
        frames = self._recording.next_frameset(self._timeout_ms / 1000)
        if frames is None and self._loop:
            self._recording.close()
            self._recording = RecordingReader(self._rs, self._bag)
            frames = self._recording.next_frameset(self._timeout_ms / 1000)
        if frames is None:
            raise InputError(f"RealSense recording {self._bag} has no more frames")
        return frames

    def close(self) -> None:
        if getattr(self, "_started", False):
            self._started = False
            if self._recording is not None:
                self._recording.close()
                return
            try:
                self._pipeline.stop()
            except RuntimeError:
                pass
