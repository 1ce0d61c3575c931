"""The one camera interface that the live RealSense, playback and the simulator implement."""

from __future__ import annotations

from abc import ABC, abstractmethod

from gripsense.camera.frame import Frame


class Camera(ABC):
    """A source of aligned RGB-D frames. Use as a context manager so the device is released."""

    @abstractmethod
    def capture(self) -> Frame:
        """The next frame. Raises HardwareError when the device fails, InputError at the end of a recording."""

    def close(self) -> None:
        """Release the device (idempotent)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
