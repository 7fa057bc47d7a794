"""Command switch between manual and autonomous actuator commands, with a deadman. Replaces the original's
topic_switch (which trusted a `secondary_override_toggle` flag and forwarded whatever came, so a dead command
stream left the rover moving).

Channels: "wheels" (a tuple of floats, e.g. Twist linear.x..angular.z) and the four Float32 actuators. One source
is selected for all channels at once:
- "manual" while manual input is fresh: some manual channel received a non-zero command within `manual_hold` s
  (so a human touching anything suppresses autonomy everywhere; a joystick idling at zero releases it);
- otherwise "auto" if an autonomous message arrived within `timeout` s;
- otherwise "none".
Deadman: each channel outputs the selected source's last value only while that channel's last message is younger
than `timeout`; otherwise (and for source "none") it outputs zero. The node publishes the output at a steady rate
so the rover's own watchdog keeps seeing fresh zeros. Pure: time comes in as a float (seconds), no rospy.
"""
import math

MANUAL, AUTO, NONE = "manual", "auto", "none"
CLOCK_JUMP = 1.0  # s: a stamp this far in the future means the clock jumped back (sim reset, bag loop): stale
CHANNELS = ("wheels", "front_arm", "back_arm", "front_drum", "back_drum")


def _zero_like(value):
    return tuple(0.0 for _ in value) if isinstance(value, tuple) else 0.0


def _is_zero(value):
    return all(v == 0.0 for v in value) if isinstance(value, tuple) else value == 0.0


def _finite(value):
    return all(math.isfinite(v) for v in value) if isinstance(value, tuple) else math.isfinite(value)


class CommandSwitch:
    def __init__(self, timeout=0.5, manual_hold=2.0, wheel_dims=6, channels=CHANNELS):
        if timeout <= 0 or manual_hold < 0:
            raise ValueError(f"timeout must be > 0 and manual_hold >= 0 (got {timeout}, {manual_hold})")
        self.timeout = float(timeout)
        self.manual_hold = float(manual_hold)
        self.channels = tuple(channels)
        self._zero = {ch: (tuple([0.0] * wheel_dims) if ch == "wheels" else 0.0) for ch in self.channels}
        # per source, per channel: (value, stamp)
        self._last = {MANUAL: {}, AUTO: {}}
        self._manual_nonzero_at = None
        self._auto_at = None

    def offer(self, source, channel, value, now):
        """Record one incoming command. Returns an error string for rejected input, else None."""
        if source not in self._last:
            return f"unknown source {source!r}"
        if channel not in self._zero:
            return f"unknown channel {channel!r}"
        value = tuple(float(v) for v in value) if isinstance(value, (tuple, list)) else float(value)
        if isinstance(value, tuple) != isinstance(self._zero[channel], tuple) or (
                isinstance(value, tuple) and len(value) != len(self._zero[channel])):
            return f"{channel}: expected a value shaped like {self._zero[channel]}, got {value}"
        if not _finite(value):
            return f"{source} {channel} command {value} is not finite; ignored"
        self._last[source][channel] = (value, now)
        if source == MANUAL and not _is_zero(value):
            self._manual_nonzero_at = now
        if source == AUTO:
            self._auto_at = now
        return None

    @staticmethod
    def _within(now, stamp, window):
        return stamp is not None and -CLOCK_JUMP < now - stamp <= window

    def source(self, now):
        if self._within(now, self._manual_nonzero_at, self.manual_hold):
            return MANUAL
        if self._within(now, self._auto_at, self.timeout):
            return AUTO
        return NONE

    def output(self, now):
        """(source, {channel: value}) to publish now."""
        src = self.source(now)
        out = dict(self._zero)
        if src != NONE:
            for ch, (value, stamp) in self._last[src].items():
                if self._within(now, stamp, self.timeout):
                    out[ch] = value
        return src, out
