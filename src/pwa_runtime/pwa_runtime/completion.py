"""The one definition of a complete run (issue 12, contract item 5); pure, no rclpy.

A run is **complete** only if

1. its own stepper's ``run_status`` (same run id) says DONE with ``steps == N``, the expected
   step count (the stepper's ``run_info`` parameter ``steps``), no ``run_status`` of that run
   says ABORTED, and
2. every expected lockstep topic holds every step ``0 .. N-1`` of that run exactly once.

Anything else is ``complete: false`` with a ``reason`` naming the first thing that failed.
The step count is never taken from the number of measurements: a run cut short (recorder
SIGTERM, plant SIGKILL, Ctrl-C, a salvaged truncated bag) has no DONE of its own and is
incomplete whatever its topics hold.

:func:`completion` is used by the recorder (the bag's custom metadata), ``analyze`` (its
report and JSON) and the launcher (``run.json``). :class:`StepTally` counts the step indices
of one topic as they arrive (the recorder's incremental use); :func:`completion` also takes a
plain sequence of step indices per topic (a bag read back).

``run_status`` rows are mappings by field name (``run``, ``state``, ``steps``; the fields of
``pwa_runtime.topics.RUN_STATUS``), so this module fixes no field order.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

from .topics import MAX_RUN_ID, RunState

__all__ = ['Completion', 'StepTally', 'TopicSteps', 'completion', 'valid_run_id']

#: Run ids are integers in [1, 2**53 - 1] stored as float64 (contract item 1).
RUN_ID_MAX = MAX_RUN_ID
_STATE_NAMES = {int(s): s.name for s in RunState}
_RUNNING, _DONE, _ABORTED = int(RunState.RUNNING), int(RunState.DONE), int(RunState.ABORTED)


def valid_run_id(value: Any) -> bool:
    """True if ``value`` is an integer run id in [1, 2**53 - 1] (int or integral float)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return False
    return math.isfinite(v) and v == int(v) and 1 <= v <= RUN_ID_MAX


def _as_int(value: Any) -> int | None:
    """``value`` as an int if it is a finite integral number, else None."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(v) or v != int(v):
        return None
    return int(v)


class StepTally:
    """The step indices of one topic of one run, counted as they arrive.

    Keeps one byte per step seen (a run of 10**6 steps costs 1 MB), so a duplicate, a gap and
    an index beyond the expected count are all told apart without keeping the messages.
    """

    __slots__ = ('_seen', 'duplicates', 'negative', 'received', 'unreadable')

    def __init__(self, steps: Iterable[Any] = ()) -> None:
        self._seen = bytearray()
        self.received = 0      # every add() call
        self.duplicates = 0    # a step index seen before
        self.negative = 0      # k < 0 (the controller's watchdog answers k = -1)
        self.unreadable = 0    # k not a finite integer
        for k in steps:
            self.add(k)

    def add(self, k: Any) -> None:
        """Count one message with step index ``k`` (any number; bad ones are counted)."""
        self.received += 1
        ki = _as_int(k)
        if ki is None or ki > RUN_ID_MAX:
            self.unreadable += 1
            return
        if ki < 0:
            self.negative += 1
            return
        if ki >= len(self._seen):
            if ki >= 1 << 31:      # absurd index: never allocate for it
                self.unreadable += 1
                return
            self._seen.extend(bytes(ki + 1 - len(self._seen)))
        if self._seen[ki]:
            self.duplicates += 1
        else:
            self._seen[ki] = 1

    def summary(self, n: int) -> TopicSteps:
        """How the counted steps compare with the expected ``0 .. n-1``."""
        seen = self._seen
        head = seen[:n]
        present = sum(head)
        missing = n - present
        first_missing = head.find(0) if missing else None
        if first_missing is not None and first_missing < 0:   # beyond what was seen
            first_missing = len(head)
        beyond = sum(seen[n:])
        return TopicSteps(received=self.received, present=present, missing=missing,
                          first_missing=first_missing, duplicates=self.duplicates,
                          beyond=beyond, negative=self.negative, unreadable=self.unreadable)


@dataclass(frozen=True)
class TopicSteps:
    """One topic's step indices against the expected ``0 .. N-1``."""

    received: int                 # messages of this run on the topic
    present: int                  # distinct steps 0 .. N-1 held
    missing: int                  # steps 0 .. N-1 not held
    first_missing: int | None     # lowest step not held (None if none)
    duplicates: int               # messages repeating a step index
    beyond: int                   # distinct step indices >= N
    negative: int                 # k < 0 (watchdog answers; never a step)
    unreadable: int               # k not a finite integer

    @property
    def exact(self) -> bool:
        """Every step 0 .. N-1 exactly once and nothing else numbered as a step."""
        return (self.missing == 0 and self.duplicates == 0 and self.beyond == 0
                and self.unreadable == 0)

    def problem(self) -> str:
        """What is wrong, one phrase ('' if :attr:`exact`)."""
        parts = []
        if self.missing:
            parts.append(f'{self.missing} steps missing (first: {self.first_missing})')
        if self.duplicates:
            parts.append(f'{self.duplicates} duplicated step indices')
        if self.beyond:
            parts.append(f'{self.beyond} step indices beyond the expected count')
        if self.unreadable:
            parts.append(f'{self.unreadable} messages with an unreadable k')
        return ', '.join(parts)


@dataclass(frozen=True)
class Completion:
    """The verdict on one run; :meth:`as_dict` is what bags, JSON and run.json carry."""

    complete: bool
    reason: str
    run_id: int | None
    expected_steps: int | None
    state: str | None                 # the run's own final state: 'DONE', 'ABORTED' or None
    steps: int | None                 # steps of that run_status
    topics: dict[str, TopicSteps] = field(default_factory=dict)
    foreign_status: int = 0           # run_status of another run (ignored)
    invalid_status: int = 0           # run_status with an unreadable run, state or steps

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (``topics``: per topic the :class:`TopicSteps` fields)."""
        return {'complete': self.complete, 'reason': self.reason, 'run_id': self.run_id,
                'expected_steps': self.expected_steps, 'state': self.state,
                'steps': self.steps, 'foreign_status': self.foreign_status,
                'invalid_status': self.invalid_status,
                'topics': {t: asdict(s) for t, s in self.topics.items()}}


def completion(run_id: Any, expected_steps: Any,
               status_messages: Iterable[Mapping[str, Any]],
               step_counts_per_topic: Mapping[str, StepTally | Iterable[Any]],
               expected_topics: Iterable[str] | None = None) -> Completion:
    """Is run ``run_id`` complete? (see the module docstring for the definition)

    Parameters
    ----------
    run_id : int
        The run's id (>= 1); a run id of 0 or None (unknown) is never complete.
    expected_steps : int or None
        N, from the stepper's ``run_info`` ``steps``; None (unknown) is never complete.
    status_messages : iterable of mappings
        Every ``run_status`` received, in order, each with at least ``run``, ``state`` and
        ``steps``. Those of another run are ignored and counted (``foreign_status``), those
        whose run, state or steps cannot be read are counted as ``invalid_status``.
    step_counts_per_topic : mapping topic -> StepTally or iterable of k
        The step indices of the messages **of this run** on each lockstep topic.
    expected_topics : iterable of str, optional
        Topics that must hold every step; default: every key of ``step_counts_per_topic``.
        An expected topic with no entry holds no step.

    Returns
    -------
    Completion
    """
    rid = _as_int(run_id)
    n = _as_int(expected_steps)
    topics = list(step_counts_per_topic) if expected_topics is None else list(expected_topics)
    foreign = invalid = 0
    state: int | None = None
    steps: int | None = None
    aborted: int | None = None   # steps of the run's first ABORTED
    done_steps: list[int] = []
    for msg in status_messages:
        try:
            r, s, st = (_as_int(msg[f]) for f in ('run', 'state', 'steps'))
        except (KeyError, TypeError, IndexError):
            invalid += 1
            continue
        if r is None or not valid_run_id(r) or s not in _STATE_NAMES or st is None or st < 0:
            invalid += 1
            continue
        if r != rid:
            foreign += 1
            continue
        if s == _ABORTED and aborted is None:
            aborted = st
        if s == _DONE:
            done_steps.append(st)
        if s != _RUNNING:
            state, steps = s, st
    if aborted is not None:
        state, steps = _ABORTED, aborted
    summaries: dict[str, TopicSteps] = {}
    if n is not None and n >= 0:
        for t in topics:
            tally = step_counts_per_topic.get(t)
            if tally is None:
                tally = StepTally()
            elif not isinstance(tally, StepTally):
                tally = StepTally(tally)
            summaries[t] = tally.summary(n)

    def verdict(ok: bool, reason: str) -> Completion:
        return Completion(ok, reason, rid if valid_run_id(rid) else None,
                          n if n is not None and n >= 0 else None,
                          _STATE_NAMES.get(state) if state is not None else None, steps,
                          summaries, foreign, invalid)

    if rid is None or not valid_run_id(rid):
        return verdict(False, f'run id unknown or invalid ({run_id!r}): cannot tell this '
                              'run from another')
    if n is None or n < 0:
        return verdict(False, f'expected step count unknown ({expected_steps!r}; no stepper '
                              'run_info with steps)')
    if aborted is not None:
        return verdict(False, f'run {rid} ABORTED after {aborted} of {n} steps')
    if not done_steps:
        extra = f' ({foreign} run_status of other runs ignored)' if foreign else ''
        return verdict(False, f'no DONE run_status of run {rid}: the run was cut short'
                              f'{extra}')
    if any(d != n for d in done_steps):
        bad = next(d for d in done_steps if d != n)
        return verdict(False, f'run {rid} DONE with {bad} steps, expected {n}')
    for t in topics:
        s = summaries[t]
        if not s.exact:
            return verdict(False, f'topic {t}: {s.problem()} of {n} steps of run {rid}')
    return verdict(True, f'run {rid} DONE with {n} steps; every expected topic '
                         f'({len(topics)}) holds steps 0..{n - 1} once')
