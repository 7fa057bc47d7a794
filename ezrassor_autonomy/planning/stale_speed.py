"""Slow down as the obstacle scan ages, so a sensor that stops arriving ends in a standstill sooner.

Why: braking from 0.4-0.5 m/s takes ~0.3 s at the Moon's friction limit (1.5 m/s^2). Starting to brake only when the
scan is declared stale (scan_timeout) puts the standstill ~0.3 s after that; ramping the speed down from
slowdown_age to scan_timeout starts the braking one camera period earlier. A scan that is merely late (a loaded
machine) costs a brief dip in speed, not a stop.
"""
import math


def stale_speed_scale(age, slowdown_age, timeout):
    """Factor in [0, 1] for the commanded speeds given the scan's age (s): 1 up to slowdown_age, 0 at timeout."""
    if not math.isfinite(age) or age >= timeout:
        return 0.0
    if age <= slowdown_age or slowdown_age >= timeout:
        return 1.0
    return (timeout - age) / (timeout - slowdown_age)
