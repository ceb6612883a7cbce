"""
Validate effort commands before anything reaches the integrator.

Every rejection has a short machine-readable reason (counted on diagnostics) and a
human-readable message (logged, throttled, by the plant node).
"""

import numpy as np

REASONS = ('wrong_length', 'not_finite', 'joint_names', 'stale_stamp', 'future_stamp',
           'beyond_sanity_bound')


class CommandError(ValueError):
    """A rejected effort command; `reason` is one of REASONS."""

    def __init__(self, reason, message):
        """Store the reason key next to the message."""
        super().__init__(message)
        self.reason = reason


def check_effort(tau):
    """Return tau as a float array (3,), or raise CommandError if not three finite numbers."""
    try:
        arr = np.asarray(tau, dtype=float)
    except (TypeError, ValueError):
        raise CommandError('not_finite', f'effort {tau!r} is not numeric') from None
    if arr.shape != (3,):
        raise CommandError('wrong_length', f'effort has {arr.size} values, expected 3')
    if not np.all(np.isfinite(arr)):
        raise CommandError('not_finite', f'effort {arr.tolist()} holds NaN or Inf')
    return arr


def check_command(names, effort, stamp_ns, expected_ns, joint_names, sanity_bound,
                  lockstep=True, max_age_ns=None):
    """
    Return the effort (3,) of a valid command, or raise CommandError with the reason.

    names: joint names of the message (must equal joint_names, same order); effort: its
    effort values; stamp_ns: its stamp; expected_ns: the state it must answer (lockstep:
    equal stamps; real time: not after expected_ns and not older than max_age_ns);
    sanity_bound (3,): largest magnitude that can be a real command.
    """
    if list(names) != list(joint_names):
        raise CommandError('joint_names', f'joint names {list(names)} do not match the model '
                           f'{list(joint_names)} (same names, same order)')
    tau = check_effort(effort)
    if stamp_ns < expected_ns:
        if lockstep or (max_age_ns is not None and expected_ns - stamp_ns > max_age_ns):
            raise CommandError('stale_stamp', f'command stamped {stamp_ns * 1e-9:.9f} s answers '
                               f'an older state than {expected_ns * 1e-9:.9f} s')
    elif stamp_ns > expected_ns:
        raise CommandError('future_stamp', f'command stamped {stamp_ns * 1e-9:.9f} s is ahead '
                           f'of the plant at {expected_ns * 1e-9:.9f} s')
    bound = np.asarray(sanity_bound, dtype=float)
    if np.any(np.abs(tau) > bound):
        raise CommandError('beyond_sanity_bound', f'effort {tau.tolist()} exceeds the sanity '
                           f'bound {bound.tolist()}')
    return tau
