"""Every colour + depth frame pair of a RealSense recording, in order, read without the pipeline's syncer.

librealsense's pipeline starts a recording in real time and pairs streams with its syncer, so
what comes out depends on thread timing: first frames go missing and a depth frame is now and
then paired with the previous colour. Here the playback device is paused and set to
non-real-time before any sensor starts, each stream lands in a small blocking queue (which
holds the playback back until we consume, so nothing is dropped and memory stays bounded),
and frames are paired by timestamp. Each pair becomes a librealsense frameset, so alignment
and filters downstream are the SDK's own.
"""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path

from gripsense.errors import InputError

_QUEUE_FRAMES = 2          # per stream: backpressure, not buffering
_POLL_S = 0.05
_END_GRACE_S = 0.25        # frames still in flight when the playback reports "stopped"


class RecordingReader:
    """Frame pairs of one recording (`.bag` or `.db3`) as framesets; `next_frameset()` is None at the end."""

    def __init__(self, rs, path: str | Path):
        self._rs = rs
        self.path = Path(path)
        try:
            self.device = rs.context().load_device(str(self.path))
        except RuntimeError as exc:
            raise InputError(f"cannot play RealSense recording {self.path} ({exc}): "
                             "record it with the RealSense Viewer or gripsense") from None
        self.playback = self.device.as_playback()
        self.playback.pause()
        self.playback.set_real_time(False)
        self._closed = threading.Event()
        self._queues = {rs.stream.depth: queue.Queue(_QUEUE_FRAMES), rs.stream.color: queue.Queue(_QUEUE_FRAMES)}
        self.profiles = {}
        self._sensors = []
        for sensor in self.device.query_sensors():
            for profile in sensor.get_stream_profiles():
                kind = profile.stream_type()
                if kind in self._queues and kind not in self.profiles:
                    self.profiles[kind] = profile.as_video_stream_profile()
                    self._sensors.append((sensor, profile))
                    break
        missing = [name for kind, name in ((rs.stream.depth, "depth"), (rs.stream.color, "colour"))
                   if kind not in self.profiles]
        if missing:
            raise InputError(f"RealSense recording {self.path} has no {' or '.join(missing)} stream: "
                             "record it with colour and depth streams")
        fps = self.profiles[rs.stream.color].fps()
        self._half_period_ms = 500.0 / fps if fps else 16.7
        self._heads = dict.fromkeys(self._queues)
        self._pending_colour = None
        self._composer = rs.processing_block(self._compose)
        self._composed = rs.frame_queue(1, keep_frames=True)
        self._composer.start(self._composed)
        for sensor, profile in self._sensors:
            sensor.open(profile)
            sensor.start(self._on_frame)
        self.playback.resume()

    @property
    def depth_profile(self):
        return self.profiles[self._rs.stream.depth]

    @property
    def colour_profile(self):
        return self.profiles[self._rs.stream.color]

    def _on_frame(self, frame) -> None:
        # Runs on the playback thread; blocking here is what paces a non-real-time playback.
        frame.keep()
        q = self._queues[frame.get_profile().stream_type()]
        while not self._closed.is_set():
            try:
                q.put(frame, timeout=_POLL_S)
                return
            except queue.Full:
                pass

    def _compose(self, depth, source) -> None:
        source.frame_ready(source.allocate_composite_frame([depth, self._pending_colour]))

    def _head(self, kind, deadline: float):
        # The oldest unpaired frame of one stream, or None once the playback has ended (or
        # stalled past the deadline) with nothing left.
        if self._heads[kind] is None:
            ended_at = None
            while self._heads[kind] is None:
                try:
                    self._heads[kind] = self._queues[kind].get(timeout=_POLL_S)
                except queue.Empty:
                    now = time.monotonic()
                    if self.playback.current_status() == self._rs.playback_status.stopped:
                        ended_at = ended_at or now
                        if now - ended_at > _END_GRACE_S:
                            return None
                    elif now > deadline:
                        return None
        return self._heads[kind]

    def next_frameset(self, timeout_s: float = 5.0):
        """The next depth + colour pair less than half a frame apart, as one frameset; None at the end."""
        rs = self._rs
        deadline = time.monotonic() + timeout_s
        while True:
            depth, colour = self._head(rs.stream.depth, deadline), self._head(rs.stream.color, deadline)
            if depth is None or colour is None:
                return None
            dt = depth.get_timestamp() - colour.get_timestamp()
            if abs(dt) <= self._half_period_ms:
                self._heads = dict.fromkeys(self._heads)
                self._pending_colour = colour
                self._composer.invoke(depth)
                return self._composed.wait_for_frame().as_frameset()
            # A frame with no partner (a stream dropped one while recording): skip the older.
            self._heads[rs.stream.depth if dt < 0 else rs.stream.color] = None

    def close(self) -> None:
        if self._closed.is_set():
            return
        self._closed.set()
        for sensor, _ in self._sensors:
            try:
                sensor.stop()
                sensor.close()
            except RuntimeError:   # already stopped by the end of the recording
                pass
