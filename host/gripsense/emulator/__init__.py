"""The firmware emulator: reference behaviour wired to a physics model of gripper, object and sensors."""
