"""The firmware emulator: reference behaviour wired to a physics model of gripper, object and sensors.

Public surface (kept stable for the pipeline and the simavr harness):

- ``emu://?object=bottle&seed=1&mu=0.4`` (protocol_emu.py): a pyserial URL the unmodified
  GripperLink opens. Stepped clock by default: ``link.port.advance(s)``, ``link.port.step(n)``,
  ``link.port.run_until(pred, timeout_s)``; ``time=realtime&speed=F`` runs it on a thread instead.
- ``link.port.board`` (board.py, EmulatedBoard): firmware core (``.core``, gripsense.slip.GripCore),
  physics (``.world``, may be replaced between grasps), sensors (``.sensors``), ``reset()``.
- ``World`` (physics.py): ``start_lift``, ``move_gripper(dz, speed, accel)``, ``set_vacuum(on,
  cup_on_face)``, ``state()`` -> WorldState (lifted, dropped, crushed, slide, forces, pressure).
- ``gripsense emulate --pty`` (pty_server.py): the same board on a pseudo-terminal in real time.
- scenarios.py: the vectors in tests/vectors/scenarios; bench.py: ``gripsense bench emulator``.

Time: one firmware sample per simulated millisecond; requests are answered at once, at the
current sample, so replies cost no simulated time.
"""
