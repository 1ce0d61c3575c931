"""Typed arm errors: SDK return codes and controller error codes turned into messages a user can act on."""

from __future__ import annotations

from gripsense.errors import HardwareError, InputError

# xArm SDK API return codes (xarm/x3/code.py APIState); 0 is success.
API_CODE_MEANING = {
    -1: "not connected to the controller",
    -2: "the arm is not enabled or not in a ready state",
    -3: "the SDK rejected the call's parameters",
    -4: "the controller does not know this command",
    -6: "the Cartesian target is outside the SDK's TCP limits",
    -7: "a joint target is outside its limit",
    -8: "a value is out of range",
    -9: "the arm is in emergency stop",
    1: "the controller has an uncleared error",
    2: "the controller has an uncleared warning",
    3: "the controller did not answer in time",
    4: "reply length error on the TCP link",
    5: "reply sequence error on the TCP link",
    6: "protocol flag error on the TCP link",
    7: "the reply does not match the command",
    8: "sending to the controller failed",
    9: "the arm is not ready to move (state not ready: enable it and set state 0)",
    10: "the result is invalid or execution failed",
    11: "other controller error",
    12: "parameter error",
    41: "timed out waiting for the vacuum pump",
    51: "the arm is in the wrong mode for this command",
    100: "timed out waiting for the motion to finish",
    101: "too many failed state checks while waiting for the motion",
}

# The controller error codes a pick most often meets (C-codes of the xArm manual); the full
# table comes from the SDK when it is installed.
CONTROLLER_ERROR_HINTS = {
    22: "self-collision: the commanded configuration folds the arm onto itself",
    23: "joint limit: a joint would leave its range",
    24: "speed exceeds the limit",
    31: "collision detected: check the cell for obstacles",
    35: "safety boundary: the target is outside the controller's boundary",
    40: "no inverse-kinematics solution for the target",
}


def controller_error_text(code: int) -> str:
    """The controller's own title for error code `code` (from the SDK's table when available)."""
    try:
        import contextlib
        import io
        with contextlib.redirect_stdout(io.StringIO()):  # `import xarm` prints its version
            from xarm.core.config.x_code import ControllerError
        title = ControllerError(code).title["en"]
    except Exception:  # noqa: BLE001 - the SDK table is optional here; fall back to ours
        title = ""
    hint = CONTROLLER_ERROR_HINTS.get(code)
    return "; ".join(t for t in (title, hint) if t) or "unknown controller error"


class ArmError(HardwareError):
    """The arm or its controller refused or failed a command. `code` is the SDK's return code,
    `controller_error` the controller's C-code when there is one (else 0)."""

    def __init__(self, message: str, code: int = 0, controller_error: int = 0):
        super().__init__(message)
        self.code = code
        self.controller_error = controller_error


class UnsafeMotionError(InputError):
    """A commanded pose lies outside the configured workspace, below the table clearance, or
    out of reach; nothing was sent to the arm."""
