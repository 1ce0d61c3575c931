"""Trapezoidal velocity profiles: how long a move of given length takes, and where it is at time t."""

from __future__ import annotations

import math


def trapezoid_duration(distance: float, speed: float, accel: float) -> float:
    """Seconds to cover `distance` starting and ending at rest with limits `speed` and `accel`."""
    distance = abs(distance)
    if distance == 0.0:
        return 0.0
    if speed <= 0 or accel <= 0:
        raise ValueError("speed and acceleration must be positive")
    ramp = speed / accel  # time to reach full speed
    if accel * ramp * ramp >= distance:  # never reaches full speed: triangle profile
        return 2.0 * math.sqrt(distance / accel)
    return 2.0 * ramp + (distance - accel * ramp * ramp) / speed


def trapezoid_progress(t: float, distance: float, speed: float, accel: float) -> float:
    """Distance covered after `t` seconds of the move (clamped to [0, distance])."""
    distance = abs(distance)
    total = trapezoid_duration(distance, speed, accel)
    if t <= 0.0 or distance == 0.0:
        return 0.0
    if t >= total:
        return distance
    peak = min(speed, math.sqrt(distance * accel))
    ramp = peak / accel
    if t < ramp:
        return 0.5 * accel * t * t
    cruise_end = total - ramp
    if t <= cruise_end:
        return 0.5 * accel * ramp * ramp + peak * (t - ramp)
    left = total - t
    return distance - 0.5 * accel * left * left
