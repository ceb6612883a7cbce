"""
Time laws s(t) along a path: the seed's single cubic and a cubic that rests at corners.

Every law maps time t (s) to (s, s_dot, s_ddot) in (m, m/s, m/s^2), starts at rest at
s = 0 for t <= 0 and holds s = length at rest for t >= t_f.  Pure Python; no ROS.
"""

import bisect
import math


class TimeLawError(ValueError):
    """Invalid time-law parameters."""


def _positive(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value <= 0.0:
        raise TimeLawError(f'{name} must be a positive number, got {value!r}')
    return float(value)


def cubic_rest_to_rest(delta, duration, t):
    """
    Return (s, s_dot, s_ddot) of the cubic from 0 to delta in duration, at 0 <= t <= duration.

    s = delta (3 tau^2 - 2 tau^3), tau = t / duration (seed eqs. 59-60 with s_0 = 0).
    """
    tau = t / duration
    return (delta * tau * tau * (3.0 - 2.0 * tau),
            6.0 * delta / duration * tau * (1.0 - tau),
            6.0 * delta / (duration * duration) * (1.0 - 2.0 * tau))


class _RestToRest:
    """A time law at rest before t = 0 and after t_f; subclasses give _inside(0 < t < t_f)."""

    def evaluate(self, t):
        """Return (s m, s_dot m/s, s_ddot m/s^2) at time t (s)."""
        t = float(t)
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if t >= self.duration:
            return self.length, 0.0, 0.0
        return self._inside(t)


class CubicTimeLaw(_RestToRest):
    """
    One cubic s(t) over the whole length (seed eqs. 59-60, and s_ddot).

    Peak speed 1.5 length / t_f at t_f / 2.  The path's corners are crossed at speed.
    """

    name = 'cubic'

    def __init__(self, length, t_f):
        self.length = _positive('path length (m)', length)
        self.duration = _positive('t_f (s)', t_f)
        self.rest_times = (0.0, self.duration)

    def _inside(self, t):
        return cubic_rest_to_rest(self.length, self.duration, t)


class RestAtCornersTimeLaw(_RestToRest):
    """
    A rest-to-rest cubic on each stretch between corners, durations proportional to length.

    breakpoints: increasing s values (m) from 0 to the length, the corners in between.
    Stretch j of length l_j lasts t_f l_j / length, so every stretch reaches the same
    peak speed 1.5 length / t_f, and s_dot = 0 at every corner.
    """

    name = 'rest_at_corners'

    def __init__(self, breakpoints, t_f):
        bp = [float(b) for b in breakpoints]
        if len(bp) < 2 or bp[0] != 0.0 or any(b1 <= b0 for b0, b1 in zip(bp, bp[1:])):
            raise TimeLawError(f'breakpoints must increase strictly from 0, got {bp}')
        self.length = _positive('path length (m)', bp[-1])
        self.duration = _positive('t_f (s)', t_f)
        self.breakpoints = tuple(bp)
        times = [0.0]
        for b in bp[1:-1]:
            times.append(self.duration * b / self.length)
        times.append(self.duration)
        self.rest_times = tuple(times)

    def _inside(self, t):
        j = bisect.bisect_right(self.rest_times, t) - 1
        t0, t1 = self.rest_times[j], self.rest_times[j + 1]
        s0, s1 = self.breakpoints[j], self.breakpoints[j + 1]
        s, sd, sdd = cubic_rest_to_rest(s1 - s0, t1 - t0, t - t0)
        return s0 + s, sd, sdd


TIME_LAWS = ('cubic', 'rest_at_corners')


def make_time_law(name, length, t_f, corners_s=()):
    """Return the time law `name` ('cubic' | 'rest_at_corners') for a path of length (m)."""
    if name == 'cubic':
        return CubicTimeLaw(length, t_f)
    if name == 'rest_at_corners':
        return RestAtCornersTimeLaw([0.0, *sorted(corners_s), float(length)], t_f)
    raise TimeLawError(f'unknown time law {name!r}; choose one of {", ".join(TIME_LAWS)}')


def time_at(law, s, iterations=80):
    """Return the earliest t (s) in [0, t_f] with law s(t) >= s (bisection; s(t) is monotone)."""
    lo, hi = 0.0, law.duration
    if s <= 0.0:
        return 0.0
    if s >= law.length:
        return hi
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if law.evaluate(mid)[0] < s:
            lo = mid
        else:
            hi = mid
    return hi
