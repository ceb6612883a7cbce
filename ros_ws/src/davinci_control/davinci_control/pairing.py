"""
Pair joint states with references by stamp (pure bookkeeping, no ROS imports).

Stamps are integer nanoseconds (docs/interfaces.md).  Two policies, one interface:

* LockstepPairer: answer a stamp once both the state and the reference for exactly that
  stamp are held.  After answering t, every held entry at or before t is dropped, and
  later arrivals older than t are stale (dropped, counted).  A state that repeats the
  last answered stamp (the plant's start-up retry) is answered again with the reference
  kept for it: the answer is a function of the pair, so repeating it is harmless.
* LatestReferencePairer (real time): answer every state with the newest reference whose
  stamp is at or before the state's; states older than the last answered one are stale.

Both bound what they hold (max_pending per stream; the oldest entry goes first).  The
payloads are opaque to this module.
"""

from dataclasses import dataclass
import typing

DEFAULT_MAX_PENDING = 1000


@dataclass(frozen=True)
class Pair:
    """A state and the reference it is answered with; t_ns is the state's stamp (ns)."""

    t_ns: int
    state: typing.Any
    reference: typing.Any
    reference_t_ns: int
    repeat: bool = False


@dataclass
class PairingStats:
    """Counters: pairs answered, repeats, stale and overflow drops per stream."""

    answered: int = 0
    repeated: int = 0
    stale_states: int = 0
    stale_references: int = 0
    dropped_states: int = 0
    dropped_references: int = 0
    unmatched_states: int = 0


class _Pairer:
    def __init__(self, max_pending=DEFAULT_MAX_PENDING):
        if int(max_pending) < 1:
            raise ValueError(f'max_pending must be at least 1, got {max_pending!r}')
        self.max_pending = int(max_pending)
        self.stats = PairingStats()
        self.last_answered_ns = None
        self._states = {}
        self._references = {}

    @property
    def pending_states(self):
        """Return the stamps (ns) of the states held, oldest first."""
        return sorted(self._states)

    @property
    def pending_references(self):
        """Return the stamps (ns) of the references held, oldest first."""
        return sorted(self._references)

    def _hold(self, table, t_ns, payload):
        table[t_ns] = payload
        if len(table) > self.max_pending:
            del table[min(table)]
            return True
        return False

    def _answer(self, t_ns, state, ref_ns, reference, repeat=False):
        self.last_answered_ns = t_ns
        self.stats.answered += 1
        if repeat:
            self.stats.repeated += 1
        return Pair(t_ns=t_ns, state=state, reference=reference, reference_t_ns=ref_ns,
                    repeat=repeat)


class LockstepPairer(_Pairer):
    """Answer a stamp once both its state and its reference are held (lockstep mode)."""

    def __init__(self, max_pending=DEFAULT_MAX_PENDING):
        """Hold at most max_pending states and as many references."""
        super().__init__(max_pending)
        self._answered_reference = None

    def add_state(self, t_ns, state):
        """Hold a state stamped t_ns (int ns); return the Pair it completes, or None."""
        t_ns = int(t_ns)
        last = self.last_answered_ns
        if last is not None and t_ns <= last:
            if t_ns == last and self._answered_reference is not None:
                return self._answer(t_ns, state, t_ns, self._answered_reference, repeat=True)
            self.stats.stale_states += 1
            return None
        if t_ns in self._references:
            return self._complete(t_ns, state, self._references[t_ns])
        if self._hold(self._states, t_ns, state):
            self.stats.dropped_states += 1
        return None

    def add_reference(self, t_ns, reference):
        """Hold a reference stamped t_ns (int ns); return the Pair it completes, or None."""
        t_ns = int(t_ns)
        last = self.last_answered_ns
        if last is not None and t_ns <= last:
            if t_ns < last:
                self.stats.stale_references += 1
            return None
        if t_ns in self._states:
            return self._complete(t_ns, self._states[t_ns], reference)
        if self._hold(self._references, t_ns, reference):
            self.stats.dropped_references += 1
        return None

    def _complete(self, t_ns, state, reference):
        for table in (self._states, self._references):
            for old in [k for k in table if k <= t_ns]:
                del table[old]
        self._answered_reference = reference
        return self._answer(t_ns, state, t_ns, reference)


class LatestReferencePairer(_Pairer):
    """Answer every state with the newest reference at or before its stamp (real time)."""

    def add_state(self, t_ns, state):
        """
        Return the Pair answering the state stamped t_ns, or None (stale or no reference).

        References older than the one used are dropped; the one used is kept for the next
        states.
        """
        t_ns = int(t_ns)
        if self.last_answered_ns is not None and t_ns < self.last_answered_ns:
            self.stats.stale_states += 1
            return None
        usable = [k for k in self._references if k <= t_ns]
        if not usable:
            self.stats.unmatched_states += 1
            return None
        ref_ns = max(usable)
        reference = self._references[ref_ns]
        for old in [k for k in usable if k < ref_ns]:
            del self._references[old]
        return self._answer(t_ns, state, ref_ns, reference)

    def add_reference(self, t_ns, reference):
        """Hold a reference stamped t_ns (int ns); never completes a Pair (returns None)."""
        t_ns = int(t_ns)
        if self._references and t_ns < min(self._references):
            self.stats.stale_references += 1
            return None
        if self._hold(self._references, t_ns, reference):
            self.stats.dropped_references += 1
        return None


def make_pairer(mode, max_pending=DEFAULT_MAX_PENDING):
    """Return the pairer for mode 'lockstep' or 'realtime'."""
    if mode == 'lockstep':
        return LockstepPairer(max_pending)
    if mode == 'realtime':
        return LatestReferencePairer(max_pending)
    raise ValueError(f"mode must be 'lockstep' or 'realtime', got {mode!r}")
