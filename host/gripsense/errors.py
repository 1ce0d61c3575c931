"""User-facing error types: each message is one line that names the thing and the fix."""


class GripsenseError(Exception):
    """An error a user can act on. The CLI prints its message on one line, no traceback."""

    exit_code = 2


class ConfigError(GripsenseError):
    """A configuration file or value is missing or invalid."""


class InputError(GripsenseError):
    """A file, array, frame or value given to gripsense is unusable."""


class HardwareError(GripsenseError):
    """A device (camera, arm, gripper board) failed or is unreachable."""

    exit_code = 3
