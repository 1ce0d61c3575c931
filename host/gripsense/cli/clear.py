"""CLI: `gripsense clear` (clear a cluttered table, issue 16) and `gripsense bench clear`."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from gripsense.errors import InputError


def register(commands) -> None:
    commands.add("clear", "clear a cluttered table: pick every object and place it, packed, in the place area",
                 _clear, _clear_args)
    commands.group("bench", "measure speed and accuracy")
    commands.add("bench clear", "clear many simulated scenes: success per attempt, objects cleared, picks per hour, "
                 "ablations", _bench, _bench_args)


def _sim_args(p) -> None:
    p.add_argument("--cell", help="cell TOML (default: $GRIPSENSE_CELL, else ./cell.toml, else, with --sim, the "
                   "packaged clearing cell, gripsense/data/cell.clearing.toml)")
    p.add_argument("--firmware", choices=("emulator", "simavr", "native"),
                   help="simulation: the gripper firmware (as `pick --firmware`; default emulator)")
    p.add_argument("--profile", help="simulation: bench-error profile: ideal, realistic (default) or harsh")
    p.add_argument("--max-attempts", type=int, help="stop after K attempts (default: twice the objects)")


def _clear_args(p) -> None:
    p.add_argument("--sim", action="store_true", help="the MuJoCo world: simulated Lite 6, camera, board and objects "
                   "(without it: the bench, the arm, camera and board the cell file names)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--objects", type=int, help="simulation: a generated scene of N objects (3-10, default 6)")
    src.add_argument("--scene", help="simulation: a scene file (JSON, see gripsense/clearing/README.md)")
    p.add_argument("--seed", type=int, help="simulation: the scene's seed (objects, how they fall, noise; default 0)")
    p.add_argument("--write-scene", metavar="FILE", help="simulation: also write the scene file of this run's scene")
    p.add_argument("--tools", choices=("both", "jaw", "cup"), default="both",
                   help="which tools the run may use (jaw, cup: the ablations)")
    p.add_argument("--no-compensation", action="store_true", help="ablation: the firmware never compensates")
    p.add_argument("--run-dir", help="run folder (default runs/clear-...)")
    p.add_argument("--no-run-dir", action="store_true", help="write no run folder")
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    _sim_args(p)


SIM_ONLY = ("objects", "scene", "seed", "write_scene", "firmware", "profile")


def _clear(args) -> int:
    from gripsense.clearing.loop import ClearOptions, run_clear
    if not args.sim:
        given = [name for name in SIM_ONLY if getattr(args, name) is not None]
        if given:
            flag = "--" + given[0].replace("_", "-")
            raise InputError(f"{flag} describes a simulated scene: add --sim, or leave it out to clear the bench's table")
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise InputError(f"--seed {seed}: use a non-negative integer")
    run_dir = None
    if not args.no_run_dir:
        stamp = time.strftime('%Y%m%d-%H%M%S')
        run_dir = args.run_dir or str(Path("runs") / (f"clear-{stamp}-seed{seed}" if args.sim else f"clear-{stamp}"))
    opts = ClearOptions(seed=seed, max_attempts=args.max_attempts, mode=args.tools,
                        compensation=not args.no_compensation, firmware=args.firmware or "emulator",
                        profile=args.profile or "realistic", cell=_cell(args) if args.sim else args.cell,
                        run_dir=run_dir, quiet=args.quiet)
    if args.sim:
        scene = _sim_scene(args, seed, opts)
    else:
        _bench_preflight(opts)
        scene = None                     # the bench's scene is what its camera sees
    result = run_clear(scene, opts)
    if args.json:
        print(json.dumps(result.to_dict(), indent=1))
    else:
        print(f"{result.cleared}/{result.objects} objects cleared in {result.attempts} attempts "
              f"({result.successes} succeeded), {result.picks_per_hour:.0f} picks/hour of simulated arm time; "
              f"stopped: {result.stopped_because}")
        if run_dir:
            print(f"run folder: {run_dir}")
    return 3 if any(a.hardware_fault for a in result.attempt_list) else 0


def _sim_scene(args, seed: int, opts):
    """The scene file given, or one generated on the run's cell with its profile."""
    from gripsense.clearing.scene import generate_scene, load_scene, save_scene
    from gripsense.config.cell import load_cell
    scene = (load_scene(args.scene) if args.scene
             else generate_scene(6 if args.objects is None else args.objects, seed, cell=load_cell(opts.cell),
                                 profile=opts.profile))
    if args.write_scene:
        save_scene(scene, args.write_scene)
    return scene


def _bench_preflight(opts) -> None:
    """The bench: the cell, the run folder, the board's port and the camera, checked before anything moves."""
    from types import SimpleNamespace

    from gripsense.pipeline.preflight import preflight
    preflight(SimpleNamespace(cell=opts.cell, run_dir=opts.run_dir, grasp_model=None, detector=None, sim=False))


def _cell(args) -> str:
    """--cell, $GRIPSENSE_CELL or ./cell.toml (cli._use_found_cell put it in args.cell), else the clearing cell."""
    from gripsense.clearing.scene import clearing_cell_path
    return args.cell or clearing_cell_path()


def _bench_args(p) -> None:
    p.add_argument("--scenes", type=int, default=50, help="how many scenes (default 50)")
    p.add_argument("--objects", type=int, nargs=2, default=(5, 8), metavar=("LOW", "HIGH"),
                   help="objects per scene, drawn in this range (default 5 8)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--conditions", default="full,no_compensation,jaw_only,cup_only",
                   help="comma-separated: full, no_compensation, jaw_only, cup_only")
    p.add_argument("--out", help="results folder (default runs/bench-clear-...)")
    p.add_argument("--resume", action="store_true", help="go on with the scenes.csv in --out")
    p.add_argument("--json", action="store_true", help="print the summary per condition as JSON on stdout")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="run scenes in N worker processes (default 1; the results do not depend on N)")
    _sim_args(p)


def _bench(args) -> int:
    from gripsense.clearing.bench import run_bench, table
    out = Path(args.out or Path("runs") / f"bench-clear-{time.strftime('%Y%m%d-%H%M%S')}")
    summary = run_bench(args.scenes, tuple(args.objects), args.seed, [c.strip() for c in args.conditions.split(",") if c.strip()],
                        out, resume=args.resume, firmware=args.firmware or "emulator",
                        profile=args.profile or "realistic", max_attempts=args.max_attempts, cell=_cell(args),
                        jobs=args.jobs, say=lambda s: print(f"gripsense: {s}", file=sys.stderr, flush=True))
    if args.json:
        print(json.dumps({"results": str(out), "conditions": summary}, indent=1))
    else:
        print(table(summary))
        print(f"results: {out}")
    return 0
