"""Lockstep and real-time pairing of joint states with references by stamp."""

from davinci_control.pairing import LatestReferencePairer, LockstepPairer, make_pairer
import pytest

MS = 1_000_000


def test_lockstep_pairs_only_equal_stamps_in_either_order():
    p = LockstepPairer()
    assert p.add_state(0, 's0') is None
    pair = p.add_reference(0, 'r0')
    assert (pair.t_ns, pair.state, pair.reference, pair.repeat) == (0, 's0', 'r0', False)
    # reference first, then state
    assert p.add_reference(1 * MS, 'r1') is None
    pair = p.add_state(1 * MS, 's1')
    assert (pair.t_ns, pair.state, pair.reference) == (MS, 's1', 'r1')
    # different stamps: no answer until both match
    assert p.add_state(2 * MS, 's2') is None
    assert p.add_reference(3 * MS, 'r3') is None
    assert p.pending_states == [2 * MS] and p.pending_references == [3 * MS]
    assert p.add_state(3 * MS, 's3').reference == 'r3'
    # the older unpaired state was dropped with the answer
    assert p.pending_states == [] and p.pending_references == []
    assert p.stats.answered == 3


def test_lockstep_drops_stale_and_repeats_last_answer():
    p = LockstepPairer()
    p.add_state(5 * MS, 's5')
    p.add_reference(5 * MS, 'r5')
    # a late reference / state older than the answer is stale
    assert p.add_reference(4 * MS, 'r4') is None
    assert p.add_state(4 * MS, 's4') is None
    assert p.stats.stale_references == 1 and p.stats.stale_states == 1
    # the plant's start-up retry repeats the last stamp: answered again, flagged
    pair = p.add_state(5 * MS, 's5')
    assert pair.repeat and pair.reference == 'r5' and p.stats.repeated == 1
    # a duplicate reference for the answered stamp is ignored, not counted stale
    assert p.add_reference(5 * MS, 'r5') is None
    assert p.stats.stale_references == 1
    assert p.pending_states == [] and p.pending_references == []


def test_lockstep_bounded_memory():
    p = LockstepPairer(max_pending=3)
    for k in range(5):
        assert p.add_state(k, k) is None
    assert p.pending_states == [2, 3, 4] and p.stats.dropped_states == 2
    with pytest.raises(ValueError):
        LockstepPairer(max_pending=0)


def test_realtime_answers_each_state_with_latest_reference_at_or_before():
    p = LatestReferencePairer()
    assert p.add_state(0, 's0') is None          # no reference yet
    assert p.stats.unmatched_states == 1
    assert p.add_reference(0, 'r0') is None      # references never answer by themselves
    assert p.add_reference(2 * MS, 'r2') is None
    pair = p.add_state(1 * MS, 's1')
    assert (pair.t_ns, pair.reference, pair.reference_t_ns) == (MS, 'r0', 0)
    pair = p.add_state(2 * MS, 's2')
    assert (pair.reference, pair.reference_t_ns) == ('r2', 2 * MS)
    assert p.pending_references == [2 * MS]      # r0 dropped, r2 kept for later states
    pair = p.add_state(3 * MS, 's3')
    assert pair.reference == 'r2'
    assert p.add_state(2 * MS, 'late') is None and p.stats.stale_states == 1
    assert p.stats.answered == 3


def test_make_pairer():
    assert isinstance(make_pairer('lockstep'), LockstepPairer)
    assert isinstance(make_pairer('realtime'), LatestReferencePairer)
    with pytest.raises(ValueError, match='mode'):
        make_pairer('sometimes')
