"""Where an attempt's simulated arm time goes: the pick's progress lines stamped with the arm's clock, cut into stages.

`_execute` (pipeline.pick) reports each step as it is reached ("waypoint: reached", ...) and the
jaw's close ("grasp: contact, holding" / "grasp: closed without contact"). A stage is the arm
time from the line before to its own line: `waypoint` is the move from the initial pose to the
waypoint, `close` the jaws closing at the grasp, `lift` the lift, `retreat` the release and the
back-off, `home` the joint move back to the initial pose (the pose the next capture needs).
Time after the last line (the world's verdict settling) is `other`.
"""

from __future__ import annotations

from collections.abc import Callable

from gripsense.pipeline.stages import Progress

STAGES = ("waypoint", "pre-grasp", "grasp", "close", "lift", "transfer", "place", "retreat", "home", "other")


class TimedProgress(Progress):
    """A quiet `Progress` that also keeps (line, arm time) for every line."""

    def __init__(self, now: Callable[[], float]):
        super().__init__(quiet=True)
        self.now = now
        self.marks: list[tuple[str, float]] = []

    def __call__(self, text: str) -> None:
        super().__call__(text)
        self.marks.append((text, float(self.now())))


def _stage(text: str, seen_start: bool) -> str | None:
    """The stage a progress line ends, or None for a line that ends none."""
    name, _, rest = text.partition(":")
    if name == "grasp" and rest.strip() != "reached":
        return "close"                      # the close's own line ("contact, holding" or "without contact")
    if rest.strip() != "reached":
        return None
    if name == "initial":
        return "home" if seen_start else None   # the first is the plan's start, where the arm already is
    return name if name in STAGES else None


def stage_times(marks: list[tuple[str, float]], t_start: float, t_end: float) -> dict[str, float]:
    """Seconds of arm time per stage (STAGES order; a stage reached twice, as a back-out's pre-grasp, adds up)."""
    out: dict[str, float] = {}
    t, seen_start = float(t_start), False
    for text, when in marks:
        stage = _stage(text, seen_start)
        if text.startswith("initial:"):
            seen_start = True
        if stage is None:
            continue
        out[stage] = out.get(stage, 0.0) + max(0.0, when - t)
        t = when
    if t_end - t > 1e-9:
        out["other"] = out.get("other", 0.0) + (t_end - t)
    return {k: round(out[k], 3) for k in STAGES if k in out}


def format_stages(stages: dict[str, float]) -> str:
    """One line: each stage's seconds and its share of the total."""
    total = sum(stages.values())
    if total <= 0:
        return "no arm time"
    return ", ".join(f"{k} {v:.1f} s ({v / total:.0%})" for k, v in stages.items()) + f"; total {total:.1f} s"
