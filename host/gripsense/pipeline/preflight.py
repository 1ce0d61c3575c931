"""Checks before a pick starts: everything a pick needs that can be checked without moving anything.

A pick that would fail on an unwritable run folder, a missing checkpoint, a bad cell file or an
absent port fails here, before the arm, camera or board is touched, with the exit status the
README documents: 2 for input and configuration, 3 for hardware.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from gripsense.errors import ConfigError, HardwareError, InputError


def check_run_dir(run_dir: str | None) -> None:
    """The run folder can be created and written: tried with a probe file, then left as it was."""
    if run_dir is None:
        return
    path = Path(run_dir)
    if path.exists() and not path.is_dir():
        raise InputError(f"run folder {path} is a file; give --run-dir a folder (or --no-run-dir)")
    created = [p for p in [path, *path.parents] if not p.exists()]
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise InputError(f"cannot write the run folder {path}: {exc.strerror or exc}; give a writable --run-dir "
                         "(or --no-run-dir)") from None
    finally:
        for folder in created:  # deepest first: only what the probe made
            try:
                folder.rmdir()
            except OSError:
                break


def check_checkpoints(grasp_model: str | None, detector: str | None) -> None:
    """The checkpoints named on the command line exist and load (weights only)."""
    if grasp_model not in (None, "pca"):
        from gripsense.grasp.checkpoint import load_checkpoint
        load_checkpoint(grasp_model)
    if detector is not None:
        if not Path(detector).is_file():
            raise ConfigError(f"detector checkpoint {detector}: no such file; train one with "
                              "`gripsense detector train` or leave out --detector to use the depth segmenter")
        from gripsense.perception.detector import load_detector
        load_detector(detector)


def check_bench_gripper(cell) -> None:
    """A bench pick needs a gripper board on a serial port that exists."""
    if cell.gripper.driver != "serial" or not cell.gripper.port:
        raise ConfigError(f"{cell.source}: [gripper] needs driver = \"serial\" and the board's port for the bench "
                          "(or add --sim to run in simulation)")
    port = cell.gripper.port
    if "://" not in port and not os.path.exists(port):
        raise HardwareError(f"gripper port {port} ([gripper] port in {cell.source}) does not exist: plug in the "
                            "board, or fix the port (`ls /dev/ttyACM*`)")


def check_bench_camera(cell) -> None:
    """The cell names a bench camera, and a live RealSense is connected (a recording needs nothing more)."""
    from gripsense.camera import BENCH_CAMERA_DRIVERS, bench_camera_error
    if cell.camera.driver not in BENCH_CAMERA_DRIVERS:
        raise bench_camera_error(cell)
    if cell.camera.driver != "realsense":
        return
    from gripsense.camera.realsense import _import_rs
    rs = _import_rs()
    serials = [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]
    if not serials:
        raise HardwareError("no RealSense camera connected: plug the D435i into a USB 3 port "
                            f"(or set [camera] driver in {cell.source} to a recording or sim)")
    if cell.camera.serial and cell.camera.serial not in serials:
        raise HardwareError(f"no RealSense camera with serial {cell.camera.serial} ([camera] serial): "
                            f"connected: {', '.join(serials)}")


def preflight(opts):
    """Every check that needs no motion, cheapest first; returns the loaded cell."""
    from gripsense.config import load_cell
    cell = load_cell(opts.cell)
    check_run_dir(opts.run_dir)
    check_checkpoints(opts.grasp_model, opts.detector)
    if getattr(opts, "rerun", None):
        from gripsense.pipeline.rerun_record import check_rerun_path
        check_rerun_path(opts.rerun)
    if not opts.sim:
        check_bench_gripper(cell)
        check_bench_camera(cell)
    return cell
