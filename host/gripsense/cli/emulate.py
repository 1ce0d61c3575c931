"""CLI: `gripsense emulate`: the emulated gripper board on a pty in real time, or writing scenario vectors."""

from __future__ import annotations

import sys


def register(commands) -> None:
    commands.add("emulate", "serve the emulated gripper board (firmware behaviour + physics) on a pty",
                 _run, _args)


def _args(p) -> None:
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--pty", action="store_true", help="open a pty, print its path on the first line, serve")
    mode.add_argument("--write-scenarios", metavar="DIR",
                      help="regenerate the scenario vectors the C tests replay (tests/vectors/scenarios)")
    p.add_argument("--object", default="bottle", help="ball, bottle, paper_cup, box or wooden_block")
    p.add_argument("--mu", type=float, help="pad friction coefficient (default: the object's)")
    p.add_argument("--mass", type=float, help="object mass in kg (default: the object's)")
    p.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    p.add_argument("--empty", action="store_true", help="no object between the jaws")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--eeprom", help="JSON file that keeps config_save across runs")
    p.add_argument("--seconds", type=float, help="stop after this many wall seconds (default: until interrupted)")


def _run(args) -> int:
    from gripsense.errors import InputError
    from gripsense.objects import get_object
    if args.write_scenarios:
        from gripsense.emulator.scenarios import write_all
        for path in write_all(args.write_scenarios):
            print(path)
        return 0
    from gripsense.emulator.board import BoardOptions
    from gripsense.emulator.pty_server import PtyServer
    if args.mu is not None and not 0 < args.mu < 3:
        raise InputError(f"--mu {args.mu} must lie in (0, 3)")
    if args.mass is not None and not 0 < args.mass < 5:
        raise InputError(f"--mass {args.mass} kg must lie in (0, 5)")
    if not 0 < args.speed <= 100:
        raise InputError(f"--speed {args.speed} must lie in (0, 100]")
    options = BoardOptions(object=get_object(args.object).name, seed=args.seed, mu=args.mu, mass_kg=args.mass,
                           present=not args.empty, eeprom_path=args.eeprom)
    server = PtyServer(options, speed=args.speed)
    print(server.path, flush=True)
    print(f"gripsense emulator: {options.object}, seed {args.seed}, {args.speed:g}x real time; Ctrl-C stops",
          file=sys.stderr, flush=True)
    try:
        server.serve(args.seconds)
    finally:
        server.close()
    return 0
