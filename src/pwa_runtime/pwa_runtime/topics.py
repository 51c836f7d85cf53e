"""Self-describing Float64MultiArray topics and the lockstep protocol every node follows.

Field-name scheme
-----------------
Every topic of the node graph is a ``std_msgs/msg/Float64MultiArray`` whose
``layout.dim[0].label`` holds the field names as one comma-separated string
(``'k,t,x,x_dot,p_a,p_b,p_l,f_l,spool'``), ``dim[0].size == dim[0].stride == len(fields)``
and ``data_offset == 0``. A :class:`TopicSpec` fixes a topic's relative name, field order,
SI units and description; it lives in one ``topics.py`` module per package
(``pwa_plant.topics``, ``pwa_controller.topics``, ``mode_switch.topics``,
``diode_circuit.topics``) and the publisher, the subscriber, the recorder, the bag analysis
and the README table all import it. :func:`to_msg` builds a message, :func:`from_msg`
checks one on receipt (labels, length, NaN/Inf, each field's plausible range ``ranges``)
and raises :class:`TopicError` (a ``ValueError``) naming the topic, the offending field,
its value and range; it works on rclpy messages and on
messages deserialised by ``rosbags`` alike, so a bag explains itself without the package.

Lockstep protocol (2 kHz simulated time, bit-for-bit repeatable)
----------------------------------------------------------------
Roles: one **stepper** owns time (``hydraulic_plant`` or ``diode_rig``); **answerers** reply
to it (``supervisor`` optional, ``controller``); the **recorder** only listens.
Topic names are relative (``--ros-args -r`` remapping and namespaces work), except
``/clock``.

==============  ===============  =====================================================
topic           publisher        fields (first three always ``k``, ``t``, ``run``)
==============  ===============  =====================================================
``/clock``      stepper          rosgraph_msgs/Clock, sim time ``t_k`` (every node runs
                                 with ``use_sim_time: true``)
``measurement`` stepper          ``k, t, run, <plant outputs>`` (pwa_plant.topics /
                                 diode_circuit.topics)
``setpoint``    supervisor       ``k, t, run, mode, <references>`` (pwa_controller.topics)
``command``     controller       :func:`command_topic`: ``k, t, run, u, u_c, status``
``run_status``  stepper          :data:`RUN_STATUS`: ``k, t, run, state, steps, faults,
                                 wall_s``
``run_info``    every node       std_msgs/String, JSON ``{"node", "parameters", "run_id",
                                 "topics": {name: {"fields", "units", "ranges"}}}``, once
                                 at start (transient-local), so a bag carries the
                                 settings and the layouts of the lockstep topics
==============  ===============  =====================================================

1. **Header.** Every lockstep message starts with ``k`` (step index, an integer stored
   as float64, exact below 2**53), ``t`` (simulated time of step ``k``, ``t = k * dt``,
   s) and ``run`` (the run id, an integer in [1, 2**53 - 1]). An answer to step ``k``
   carries the same ``k``, ``t`` and ``run``. :func:`lockstep_topic` builds such a spec,
   :func:`step_index` reads ``k`` back, :func:`lockstep_header` the ``(k, run)`` of a
   message whose payload failed its checks.
2. **Run id.** Every lockstep node has the parameter ``run_id`` (0 by default). The stepper
   with 0 draws a random id at start; a listener with 0 binds to the run of the first valid
   message (:class:`pwa_runtime.lockstep.RunBinding`) and rejects and counts every other
   run's message. A stepper refuses to start when another stepper publishes
   ``measurement`` on the domain, and stops a run with two ``command`` publishers; a
   controller refuses to start when another node publishes ``command``.
   **Ranges.** A value outside its field's range, NaN or Inf is rejected like a NaN
   (:meth:`TopicSpec.check_values`); ``allow_nonfinite=True`` reads what was recorded.
3. **QoS.** All lockstep topics use :func:`lockstep_qos` (reliable, transient-local,
   keep-last :data:`QOS_DEPTH`), publishers and subscriptions alike, so a message published
   before a late reader matched (startup race between supervisor and controller, recorder)
   still reaches it, and a slow recorder does not lose samples. ``/clock`` uses
   :func:`clock_qos` (reliable, volatile, the same depth) for the same reason.
4. **Start.** The stepper waits until ``measurement`` has at least ``min_subscribers``
   matched subscriptions and ``command`` at least one matched publisher (parameter
   ``start_timeout`` s wall-clock; on expiry it publishes ``run_status`` ABORTED and exits
   non-zero with a message naming what is missing). Then it publishes step 0. Gates make
   those two counts mean "the whole graph is connected": the controller creates its
   ``command`` publisher only once its ``setpoint`` subscription has a publisher (or at once
   without a supervisor) and it knows the measurement layout; the recorder subscribes to
   ``measurement`` only once each of its other expected topics (parameter ``expect``) has
   a publisher.
5. **Step k.** The stepper publishes ``measurement`` k (noise from its own seeded
   generator), then ``/clock = t_k`` (after it, so that /clock's delivery to every node's
   time source is off the chain's critical path; no node's lockstep logic reads its ROS
   clock, and the bag stamps every message with its own ``t``). The supervisor answers
   measurement k with ``setpoint`` k.
   The controller, once it holds measurement k *and* setpoint k (either arrival order),
   answers with ``command`` k. Only on receiving command k does the stepper hold ``u`` for
   ``dt``, integrate to ``k + 1`` and publish measurement ``k + 1``. Nothing else is
   published in between, so the run cannot depend on the machine's speed. Variant
   ``supervisor_lag: 1``: the controller answers measurement k with the latest setpoint
   (k - 1; setpoint 0 for k = 0) without waiting, saving one hop per step.
   A controller without a supervisor (``law: state_feedback``, e.g. the diode loop) answers
   measurement k at once, reading its reference from a parameter or from a measurement
   field (``reference_field``).
6. **Order.** Each receiver knows the ``k`` it expects next. ``k`` below it (a duplicate
   or stale sample) is dropped and counted; ``k`` above it is a protocol fault: logged,
   counted, rejected.
7. **Faults.** A message failing :func:`from_msg` (labels, length, NaN/Inf, a value
   outside its range) is rejected with a logged reason and counted. If its header is
   readable (:func:`lockstep_header`, same run) the controller answers that step with
   ``u = 0``, status 1 (the rig's emergency circuit shuts the valve; the law's integrator
   and filter are reset) so the loop goes on; a message whose header cannot be read is
   dropped and never answered (no step is guessed). The stepper ignores a rejected command
   (``u`` outside the range its plant can apply, another run's) and keeps waiting; after
   ``command_timeout`` s wall-clock without a valid command k it publishes ``run_status``
   ABORTED and exits 1 with a message naming the step it waited for. The controller's
   watchdog: if it holds a measurement it cannot answer (setpoint missing) for
   ``watchdog_timeout`` s it answers it with ``u = 0``; if measurements stop altogether it
   publishes ``u = 0`` with ``k = -1``
   (:data:`WATCHDOG_STEP`), which steppers count as a fault and never integrate. After
   ``watchdog_limit`` watchdog answers in a row the stepper stops the run ABORTED. A
   listener leaves (exit 1) after ``input_timeout`` s without a valid input; SIGINT/SIGTERM
   make the stepper publish ABORTED before it exits (130).
8. **End of run.** After integrating the command of the last step ``N - 1`` the stepper
   publishes ``run_status`` with ``state = DONE``, ``k = steps = N``, ``t = N * dt``,
   ``faults`` = number of rejected messages, ``wall_s`` = wall-clock seconds from step 0
   to the end (the run's real-time factor is ``t / wall_s``), and exits 0 after a short
   linger (until the other nodes have left, at most ``linger`` s). Measurements
   are therefore ``k = 0 .. N-1``, each answered once: a complete bag holds N messages on
   ``measurement``, ``setpoint`` (if a supervisor ran), ``command`` and ``/clock``. Every
   other node exits 0 when it reads a ``run_status`` of its own run with ``state !=
   RUNNING`` (``state`` exactly 0, 1 or 2: :func:`run_state`; a spoofed one is counted; the
   recorder first writes it and closes the bag). ABORTED (``state = 2``) ends a run the
   same way with ``steps`` = steps integrated, and the stepper exits 1.

Writing another stepper
-----------------------
Reuse, do not re-implement: subclass :class:`pwa_runtime.stepper.StepperNode` (set its
parameter table, measurement spec and command fields; give it ``build_plant`` returning an
object with ``step(u, dt)`` and ``measure()``). It does rules 1 and 3-7 with
:class:`pwa_runtime.lockstep.Stepper`; :mod:`pwa_runtime.node` has ``create_node``, ``spin``
(the fast loop), ``main_wrapper``, ``publish_status``, ``publish_run_info`` and
``FaultLog``; :func:`encode_cdr` / :func:`decode_cdr` are the per-message fast path (raw
subscriptions, ``publish(bytes)``); :class:`pwa_runtime.params.ParamTable` declares the
parameters. ``hydraulic_plant`` (``pwa_plant.node``) and ``diode_rig``
(``diode_circuit.node``) are the two steppers of this workspace. The generic controller
answers a stepper with ``law: state_feedback``, ``with_setpoint: false``; the command's
``u`` is the rig's input.
"""

from __future__ import annotations

import enum
import math
import struct
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from operator import le as _le
from typing import Any

import numpy as np

__all__ = [
    'CLOCK_TOPIC',
    'FLOAT64_MULTI_ARRAY',
    'FieldReader',
    'COMMAND_FIELDS',
    'LOCKSTEP_FIELDS',
    'LOCKSTEP_RANGES',
    'LOCKSTEP_UNITS',
    'MAX_INDEX',
    'QOS_DEPTH',
    'RUN_INFO_TOPIC',
    'RUN_STATUS',
    'STRING',
    'STEP_FIELD',
    'TIME_FIELD',
    'TIME_RANGE',
    'WATCHDOG_STEP',
    'HEADER_SIZE',
    'MAX_RUN_ID',
    'RUN_FIELD',
    'STATUS_FAULT',
    'STATUS_OK',
    'STATUS_WATCHDOG',
    'UNBOUNDED',
    'RunState',
    'command_topic',
    'run_state',
    'status_of',
    'clock_qos',
    'TopicError',
    'TopicSpec',
    'cdr_layout',
    'decode_cdr',
    'encode_cdr',
    'from_msg',
    'labels_of',
    'lockstep_header',
    'lockstep_qos',
    'lockstep_topic',
    'markdown_table',
    'step_index',
    'to_msg',
]

FLOAT64_MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
STRING = 'std_msgs/msg/String'
RUN_INFO_TOPIC = 'run_info'
CLOCK_TOPIC = '/clock'
STEP_FIELD = 'k'
TIME_FIELD = 't'
RUN_FIELD = 'run'
LOCKSTEP_FIELDS = (STEP_FIELD, TIME_FIELD, RUN_FIELD)
LOCKSTEP_UNITS = ('1', 's', '1')
HEADER_SIZE = len(LOCKSTEP_FIELDS)   # payload of a lockstep message: data[HEADER_SIZE:]
WATCHDOG_STEP = -1  # k of a controller watchdog's zero command: never integrated
MAX_INDEX = 2 ** 53 - 1   # largest integer a float64 holds exactly (k, run, counts)
MAX_RUN_ID = MAX_INDEX
UNBOUNDED = (-math.inf, math.inf)
# t = k * dt: every node's t_end is at most 1e5 s (parameter tables), x10 margin; the
# watchdog's zero command carries t = -dt >= -0.1 s (dt <= 0.1 s in every table)
TIME_RANGE = (-0.1, 1e6)
LOCKSTEP_RANGES = ((float(WATCHDOG_STEP), float(MAX_INDEX)), TIME_RANGE,
                   (1.0, float(MAX_RUN_ID)))
_BIG = 1.7976931348623157e308   # float max: an infinite bound still rejects +-inf and NaN
QOS_DEPTH = 5000   # samples kept per writer and reader: a recorder may lag this far


class TopicError(ValueError):
    """A message that does not match its :class:`TopicSpec` (reason in the text)."""


class RunState(enum.IntEnum):
    """``state`` field of :data:`RUN_STATUS` (exactly 0, 1 or 2: :func:`run_state`)."""

    RUNNING = 0
    DONE = 1
    ABORTED = 2


def run_state(value: float) -> RunState:
    """The :class:`RunState` of a received ``state`` value; ``TopicError`` unless it is
    exactly 0, 1 or 2 (1.5, -1, 3, NaN are rejected, never truncated)."""
    if value == 0.0:
        return RunState.RUNNING
    if value == 1.0:
        return RunState.DONE
    if value == 2.0:
        return RunState.ABORTED
    raise TopicError(f'topic {RUN_STATUS.name!r}: state = {value!r} is not 0, 1 or 2')


@dataclass(frozen=True)
class TopicSpec:
    """Name, field order, units and description of one Float64MultiArray topic.

    Parameters
    ----------
    name : str
        Relative topic name (``'measurement'``), or absolute where it must be.
    fields : tuple of str
        Field names in array order; no commas or whitespace, unique.
    units : tuple of str
        SI unit of each field (``'1'`` for dimensionless).
    description : str
        One line for the README/topic table.
    msg_type : str
        ROS message type (always Float64MultiArray for this scheme).
    ranges : tuple of (float, float), optional
        Plausible range of each field, inclusive (the sensor's or actuator's physical
        range, with its source beside the spec); ``(-inf, inf)`` (:data:`UNBOUNDED`, the
        default) only where a field has no bound. A received value outside is rejected
        like a NaN (:meth:`validate`, :func:`decode_cdr`); +-inf and NaN always are.
    """

    name: str
    fields: tuple[str, ...]
    units: tuple[str, ...]
    description: str
    msg_type: str = FLOAT64_MULTI_ARRAY
    ranges: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, 'fields', tuple(self.fields))
        object.__setattr__(self, 'units', tuple(self.units))
        ranges = self.ranges if self.ranges is not None else (UNBOUNDED,) * len(self.fields)
        try:
            ranges = tuple((float(lo), float(hi)) for lo, hi in ranges)
        except (TypeError, ValueError):
            raise ValueError(f'TopicSpec {self.name!r}: ranges must be (lo, hi) pairs, '
                             f'got {self.ranges!r}') from None
        if len(ranges) != len(self.fields):
            raise ValueError(f'TopicSpec {self.name!r}: {len(self.fields)} fields but '
                             f'{len(ranges)} ranges')
        for f, (lo, hi) in zip(self.fields, ranges):
            if not lo <= hi:   # also rejects NaN bounds
                raise ValueError(f'TopicSpec {self.name!r}: range of {f!r} [{lo}, {hi}] '
                                 'is empty')
        object.__setattr__(self, 'ranges', ranges)
        # the checks' bounds: an infinite bound becomes the largest float, so that one
        # comparison per bound rejects NaN and +-inf as well (see decode_cdr)
        object.__setattr__(self, '_lo', tuple(max(lo, -_BIG) for lo, _ in ranges))
        object.__setattr__(self, '_hi', tuple(min(hi, _BIG) for _, hi in ranges))
        object.__setattr__(self, '_lockstep', self.fields[:HEADER_SIZE] == LOCKSTEP_FIELDS)
        object.__setattr__(self, '_label', ','.join(self.fields))   # read per message
        if not self.name or any(c.isspace() for c in self.name):
            raise ValueError(f'TopicSpec: invalid topic name {self.name!r}')
        if not self.fields:
            raise ValueError(f'TopicSpec {self.name!r}: fields must not be empty')
        if len(self.units) != len(self.fields):
            raise ValueError(
                f'TopicSpec {self.name!r}: {len(self.fields)} fields but '
                f'{len(self.units)} units')
        for f in self.fields:
            if not f or ',' in f or any(c.isspace() for c in f):
                raise ValueError(f'TopicSpec {self.name!r}: invalid field name {f!r}')
        if len(set(self.fields)) != len(self.fields):
            raise ValueError(f'TopicSpec {self.name!r}: duplicate field names {self.fields}')

    @property
    def label(self) -> str:
        """The ``layout.dim[0].label`` string: field names joined by commas."""
        return self._label

    @property
    def size(self) -> int:
        """Number of float64 values per message."""
        return len(self.fields)

    @property
    def is_lockstep(self) -> bool:
        """True if the first fields are ``k, t, run`` (see the module docstring)."""
        return self._lockstep

    def range(self, field: str) -> tuple[float, float]:
        """Plausible range ``(lo, hi)`` of ``field``."""
        return self.ranges[self.index(field)]

    def check_values(self, vals: Sequence[float]) -> None:
        """Raise :class:`TopicError` naming the first field outside its range (NaN and
        +-inf always are), or a lockstep header whose ``k`` or ``run`` is no integer.

        One pass of two comparisons per field when every value is plausible.
        """
        lo, hi = self._lo, self._hi
        if all(map(_le, lo, vals)) and all(map(_le, vals, hi)):
            if self._lockstep and not (float(vals[0]).is_integer()
                                         and float(vals[2]).is_integer()):
                f = STEP_FIELD if not float(vals[0]).is_integer() else RUN_FIELD
                v = vals[0] if f == STEP_FIELD else vals[2]
                raise TopicError(f'topic {self.name!r}: field {f!r} = {float(v)!r} is not '
                                 'an integer')
            return
        for f, v, a, b, r in zip(self.fields, vals, lo, hi, self.ranges):
            if not a <= v <= b:
                v = float(v)
                if not math.isfinite(v):
                    raise TopicError(f'topic {self.name!r}: field {f!r} is {v!r}')
                raise TopicError(f'topic {self.name!r}: field {f!r} = {v!r} is outside '
                                 f'its range [{r[0]:g}, {r[1]:g}]')

    def describe(self) -> dict[str, list]:
        """``{"fields": [...], "units": [...], "ranges": [[lo, hi], ...]}`` (run_info)."""
        return {'fields': list(self.fields), 'units': list(self.units),
                'ranges': [list(r) for r in self.ranges]}

    @classmethod
    def from_description(cls, name: str, d: Mapping[str, Any],
                         description: str = '') -> TopicSpec:
        """The spec :meth:`describe` gave (``ValueError`` if ``d`` is no such dict)."""
        try:
            return cls(name, tuple(d['fields']), tuple(d['units']),
                       description or f'layout of {name} announced in run_info',
                       ranges=tuple(tuple(r) for r in d['ranges']))
        except (KeyError, TypeError) as exc:
            raise ValueError(f'topic {name!r}: malformed layout description ({exc!r})') \
                from None

    def index(self, field: str) -> int:
        """Position of ``field`` in the array; ``KeyError`` naming the topic if absent."""
        try:
            return self.fields.index(field)
        except ValueError:
            raise KeyError(
                f'topic {self.name!r} has no field {field!r} (fields: {self.label})') from None

    def unit(self, field: str) -> str:
        """SI unit of ``field``."""
        return self.units[self.index(field)]

    def pack(self, values: Mapping[str, float] | Sequence[float] | np.ndarray) -> np.ndarray:
        """Values in field order as a float64 array (mapping: every field, no extras)."""
        if isinstance(values, Mapping):
            missing = [f for f in self.fields if f not in values]
            extra = [f for f in values if f not in self.fields]
            if missing or extra:
                raise TopicError(
                    f'topic {self.name!r}: missing fields {missing}, unknown fields {extra}')
            arr = np.array([float(values[f]) for f in self.fields], dtype=np.float64)
        else:
            arr = np.asarray(values, dtype=np.float64).reshape(-1)
        if arr.size != self.size:
            raise TopicError(
                f'topic {self.name!r}: expected {self.size} values ({self.label}), '
                f'got {arr.size}')
        return arr

    def as_dict(self, data: Sequence[float] | np.ndarray) -> dict[str, float]:
        """Field name -> value for one message's data (length-checked)."""
        arr = self.pack(data)
        return {f: float(v) for f, v in zip(self.fields, arr)}

    def validate(self, label: str, data: Any, *, allow_nonfinite: bool = False) -> np.ndarray:
        """Check a received ``label`` and ``data`` against this spec; return a copy.

        Raises
        ------
        TopicError
            Labels differ from the spec's field names, the length is wrong, or (unless
            ``allow_nonfinite``) a value is NaN, infinite or outside its range, or a
            lockstep ``k``/``run`` is no integer; the text names topic and field.
        """
        if label != self.label:
            if not label:
                raise TopicError(f'topic {self.name!r}: message has no field labels '
                                 f'(expected {self.label!r})')
            raise TopicError(
                f'topic {self.name!r}: field labels {label!r} differ from {self.label!r}')
        arr = np.array(data, dtype=np.float64).reshape(-1)
        if arr.size != self.size:
            raise TopicError(
                f'topic {self.name!r}: expected {self.size} values ({self.label}), '
                f'got {arr.size}')
        if not allow_nonfinite:
            self.check_values(arr.tolist())
        return arr


def lockstep_topic(name: str, fields: Iterable[str], units: Iterable[str],
                   description: str,
                   ranges: Iterable[tuple[float, float]] | None = None) -> TopicSpec:
    """A :class:`TopicSpec` whose fields are ``('k', 't', 'run') + fields``.

    Parameters
    ----------
    name : str
        Relative topic name.
    fields, units : iterable of str
        The payload fields and their SI units (without the header ``k, t, run``).
    description : str
        One line for the topic table.
    ranges : iterable of (float, float), optional
        Plausible range of each payload field (default unbounded: finite only); the
        header's ranges are :data:`LOCKSTEP_RANGES` (``k`` >= -1, ``run`` >= 1, both
        integers; ``t`` within :data:`TIME_RANGE`).
    """
    fields = tuple(fields)
    payload = tuple(ranges) if ranges is not None else (UNBOUNDED,) * len(fields)
    return TopicSpec(name, LOCKSTEP_FIELDS + fields, LOCKSTEP_UNITS + tuple(units),
                     description, ranges=LOCKSTEP_RANGES + payload)


_COUNT = (0.0, float(MAX_INDEX))
RUN_STATUS = lockstep_topic(
    'run_status', ('state', 'steps', 'faults', 'wall_s'), ('1', '1', '1', 's'),
    'End-of-run signal from the stepper: state 0 running, 1 done, 2 aborted; steps '
    'integrated; messages rejected; wall-clock time of the run.',
    # state: RunState; steps, faults: counts; wall_s: wall-clock time of a run of at most
    # 1e5 s simulated (t_end's bound) at a real-time factor down to 1e-4
    ranges=((0.0, 2.0), _COUNT, _COUNT, (0.0, 1e9)))

#: ``command`` status values (:func:`command_topic`)
STATUS_OK = 0
STATUS_FAULT = 1      # an input was rejected: the valve is zeroed for this step
STATUS_WATCHDOG = 2   # inputs missing: the valve is zeroed
COMMAND_FIELDS = ('u', 'u_c', 'status')


def command_topic(u_range: tuple[float, float], u_unit: str = '1',
                  description: str = '') -> TopicSpec:
    """The lockstep ``command`` spec (``k, t, run, u, u_c, status``) with the plausible
    range of ``u`` the reader can apply (the one declared layout every stepper reads).

    ``u_c`` (the law's output before compensator and saturation) is only required finite;
    ``status`` is :data:`STATUS_OK`, :data:`STATUS_FAULT` or :data:`STATUS_WATCHDOG`.
    """
    return lockstep_topic(
        'command', COMMAND_FIELDS, (u_unit, u_unit, '1'),
        description or 'Input of step k (saturated), the law output before the '
        'compensator, and status 0 ok / 1 input rejected, zeroed / 2 watchdog, zeroed.',
        ranges=(tuple(u_range), UNBOUNDED, (float(STATUS_OK), float(STATUS_WATCHDOG))))


def status_of(data: Sequence[float] | np.ndarray) -> tuple[int, RunState, int]:
    """``(run, state, steps)`` of a checked :data:`RUN_STATUS` message's data
    (``TopicError`` unless ``state`` is exactly 0, 1 or 2 and ``steps`` an integer)."""
    state = run_state(float(data[3]))
    steps = float(data[4])
    if not (math.isfinite(steps) and steps.is_integer() and steps >= 0):
        raise TopicError(f'topic {RUN_STATUS.name!r}: steps = {steps!r} is not an integer '
                         '>= 0')
    return int(data[2]), state, int(steps)


def labels_of(msg: Any) -> tuple[str, ...]:
    """Field names carried by a Float64MultiArray (rclpy or rosbags message)."""
    dims = msg.layout.dim
    if not len(dims) or not dims[0].label:
        return ()
    return tuple(dims[0].label.split(','))


_LAYOUT_CACHE: dict[str, Any] = {}


def _layout(spec: TopicSpec) -> Any:
    """A shared MultiArrayLayout for ``spec`` (messages only read it when serialised)."""
    lay = _LAYOUT_CACHE.get(spec.label)
    if lay is None:
        from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

        lay = MultiArrayLayout(
            dim=[MultiArrayDimension(label=spec.label, size=spec.size, stride=spec.size)],
            data_offset=0)
        _LAYOUT_CACHE[spec.label] = lay
    return lay


def to_msg(spec: TopicSpec, values: Mapping[str, float] | Sequence[float] | np.ndarray,
           msg: Any = None) -> Any:
    """Build (or refill ``msg``) a ``std_msgs/msg/Float64MultiArray`` for ``spec``.

    Parameters
    ----------
    spec : TopicSpec
        The topic.
    values : mapping or sequence of float
        Field values, in spec order or by name.
    msg : Float64MultiArray, optional
        A message to refill instead of allocating one.

    Returns
    -------
    std_msgs.msg.Float64MultiArray
        ``layout.dim[0].label`` = the spec's field names, ``data`` = the values.

    Raises
    ------
    TopicError
        Wrong number of values or wrong field names. Non-finite values are sent as they
        are (the receiver rejects them); a publisher that must not send them checks first.
    """
    arr = spec.pack(values)
    if msg is None:
        from std_msgs.msg import Float64MultiArray

        msg = Float64MultiArray()
    msg.layout = _layout(spec)
    msg.data = arr.tolist()
    return msg


def from_msg(spec: TopicSpec, msg: Any, *, allow_nonfinite: bool = False) -> np.ndarray:
    """Check a received Float64MultiArray against ``spec`` and return its data.

    Parameters
    ----------
    spec : TopicSpec
        The topic the message arrived on.
    msg : Float64MultiArray
        An rclpy message or one deserialised by rosbags.
    allow_nonfinite : bool
        Accept NaN/Inf (bag analysis of faulty runs); default rejects them.

    Returns
    -------
    numpy.ndarray
        float64 values in the spec's field order (a copy).

    Raises
    ------
    TopicError
        Missing or different field labels, wrong length, NaN or Inf; the text names the
        topic and the offending field or value.
    """
    try:
        dims = msg.layout.dim
        label = dims[0].label if len(dims) else ''
        data = msg.data
    except AttributeError as exc:
        raise TopicError(f'topic {spec.name!r}: not a Float64MultiArray ({exc})') from None
    return spec.validate(label, data, allow_nonfinite=allow_nonfinite)


class FieldReader:
    """Reads a topic of a declared layout (another package's spec) by the fields it needs.

    The layout always comes from a declared :class:`TopicSpec` (imported, or announced in
    the publisher's ``run_info``), never from a received message: a message labelled
    differently is rejected, it cannot change what later messages must look like.

    Parameters
    ----------
    spec : TopicSpec
        The declared layout (labels, length, ranges).
    required : iterable of str
        Fields the reader uses; ``ValueError`` at construction if the spec lacks one.
    """

    def __init__(self, spec: TopicSpec, required: Iterable[str] = ()) -> None:
        if not isinstance(spec, TopicSpec):
            raise TypeError(f'FieldReader: spec must be a TopicSpec, got {spec!r}')
        self.spec = spec
        self.name = spec.name
        self.required = tuple(required)
        missing = [f for f in self.required if f not in spec.fields]
        if missing:
            raise ValueError(f'topic {spec.name!r}: fields {missing} missing from its layout '
                             f'{spec.label!r}')

    def read(self, msg: Any, *, allow_nonfinite: bool = False) -> np.ndarray:
        """Checked data of ``msg`` (a message or its serialised bytes) in the spec's field
        order (see :func:`from_msg`, :func:`decode_cdr`)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            return decode_cdr(self.spec, msg, allow_nonfinite=allow_nonfinite)
        return from_msg(self.spec, msg, allow_nonfinite=allow_nonfinite)

    def index(self, field: str) -> int:
        """Position of ``field``."""
        return self.spec.index(field)


# --------------------------------------------------------------------------- CDR fast path
# A Float64MultiArray with one labelled dimension, serialised (little-endian CDR, as rmw
# does): header, dim count, label (length incl. NUL, bytes, NUL), pad to 4, size, stride,
# data_offset, data count, pad to 8, doubles. The bytes before the doubles depend only on
# the spec, so encoding is one concatenation and decoding one comparison and a frombuffer;
# both skip building Python message objects (tens of microseconds per message in rclpy).
_U32 = struct.Struct('<I')
_PREFIX_CACHE: dict[str, bytes] = {}
_CHECK_CACHE: dict[str, tuple[int, int, int, bytes, struct.Struct]] = {}


def _pad(pos: int, align: int) -> int:
    return (-(pos - 4)) % align   # CDR alignment counts from the end of the 4-byte header


def _prefix(spec: TopicSpec) -> bytes:
    pre = _PREFIX_CACHE.get(spec.label)
    if pre is None:
        lab = spec.label.encode() + b'\x00'
        b = bytearray(b'\x00\x01\x00\x00')
        b += _U32.pack(1) + _U32.pack(len(lab)) + lab
        b += b'\x00' * _pad(len(b), 4)
        b += _U32.pack(spec.size) + _U32.pack(spec.size) + _U32.pack(0) + _U32.pack(spec.size)
        b += b'\x00' * _pad(len(b), 8)
        pre = bytes(b)
        _PREFIX_CACHE[spec.label] = pre
        # padding bytes are not specified (rmw leaves them uninitialised): the check compares
        # header + label, and the integers after the label's padding
        end_label = 12 + len(lab)
        start_ints = end_label + _pad(end_label, 4)
        _CHECK_CACHE[spec.label] = (end_label, start_ints, start_ints + 16, pre,
                                    struct.Struct(f'<{spec.size}d'))
    return pre


def encode_cdr(spec: TopicSpec, values: Sequence[float] | np.ndarray) -> bytes:
    """Serialised Float64MultiArray of ``spec`` (what ``serialize_message(to_msg(...))``
    gives), for ``Publisher.publish(bytes)``."""
    pre = _prefix(spec)
    try:
        return pre + _CHECK_CACHE[spec.label][4].pack(*values)
    except struct.error:
        n = len(np.asarray(values).reshape(-1))
        raise TopicError(f'topic {spec.name!r}: expected {spec.size} values ({spec.label}), '
                         f'got {n}') from None


def cdr_layout(raw: bytes | memoryview) -> tuple[tuple[str, ...], int, int]:
    """``(labels, count, data_offset_in_bytes)`` of a serialised Float64MultiArray.

    Raises
    ------
    TopicError
        The bytes are not a little-endian CDR Float64MultiArray.
    """
    try:
        if bytes(raw[:2]) != b'\x00\x01':
            raise TopicError('not little-endian CDR')
        pos = 4
        (ndim,) = _U32.unpack_from(raw, pos)
        pos += 4
        labels: tuple[str, ...] = ()
        for i in range(ndim):
            (n,) = _U32.unpack_from(raw, pos)
            pos += 4
            if i == 0 and n > 1:
                labels = tuple(bytes(raw[pos:pos + n - 1]).decode().split(','))
            pos += n
            pos += _pad(pos, 4) + 8
        pos += 4
        (count,) = _U32.unpack_from(raw, pos)
        pos += 4
        pos += _pad(pos, 8)
    except (struct.error, UnicodeDecodeError, TypeError, ValueError, IndexError) as exc:
        raise TopicError(f'malformed Float64MultiArray ({exc})') from None
    if pos + 8 * count > len(raw):
        raise TopicError(f'truncated Float64MultiArray: {count} values announced, '
                         f'{(len(raw) - pos) // 8} present')
    return labels, count, pos


def decode_cdr(spec: TopicSpec, raw: bytes | memoryview, *,
               allow_nonfinite: bool = False) -> np.ndarray:
    """:func:`from_msg` on serialised bytes (a raw subscription's message).

    Raises
    ------
    TopicError
        As :func:`from_msg`: labels, length, NaN/Inf, a value outside its range, a
        lockstep ``k``/``run`` that is no integer; or bytes that are no Float64MultiArray.
    """
    pre = _prefix(spec)
    n = len(pre)
    e_lab, s_int, e_int, _, unpack = _CHECK_CACHE[spec.label]
    if (len(raw) == n + 8 * spec.size and raw[:e_lab] == pre[:e_lab]
            and raw[s_int:e_int] == pre[s_int:e_int]):
        vals = unpack.unpack_from(raw, n)
        if not allow_nonfinite:
            spec.check_values(vals)
        return np.array(vals)
    try:
        labels, count, pos = cdr_layout(raw)
    except TopicError as exc:
        raise TopicError(f'topic {spec.name!r}: {exc}') from None
    data = np.frombuffer(raw, dtype='<f8', count=count, offset=pos)
    return spec.validate(','.join(labels), data, allow_nonfinite=allow_nonfinite)


def step_index(spec: TopicSpec, data: Sequence[float] | np.ndarray) -> int:
    """The step index ``k`` of a lockstep message's data (checked to be an integer >= -1).

    Raises
    ------
    TopicError
        ``spec`` is not a lockstep topic, or ``k`` is not an integer >= -1.
    """
    if not spec.is_lockstep:
        raise TopicError(f'topic {spec.name!r} has no step index (fields {spec.label})')
    try:
        k = float(data[0])
    except (TypeError, ValueError, IndexError):
        raise TopicError(f'topic {spec.name!r}: no step index in {data!r}') from None
    if not math.isfinite(k) or k != math.floor(k) or not WATCHDOG_STEP <= k <= MAX_INDEX:
        raise TopicError(f'topic {spec.name!r}: step index k = {k!r} is not an integer >= -1')
    return int(k)


def lockstep_header(spec: TopicSpec, msg: Any) -> tuple[int, int]:
    """``(k, run)`` of a message of exactly ``spec``'s layout (labels, length) whose header
    ``k, t, run`` passes its checks, though a payload value may not.

    A receiver answers such a message with a fault for step ``k`` of run ``run``; any other
    bad message is dropped (its step cannot be trusted, it never takes a step).

    Raises
    ------
    TopicError
        Not a lockstep spec, other labels or length, or a header value outside its range
        or not an integer.
    """
    if not spec.is_lockstep:
        raise TopicError(f'topic {spec.name!r} has no lockstep header (fields {spec.label})')
    try:
        if isinstance(msg, (bytes, bytearray, memoryview)):
            labels, count, pos = cdr_layout(msg)
            if labels != spec.fields or count != spec.size:
                raise TopicError(f'topic {spec.name!r}: layout {",".join(labels)!r} x {count} '
                                 f'is not {spec.label!r}')
            head = _HEAD.unpack_from(msg, pos)
        else:
            if labels_of(msg) != spec.fields or len(msg.data) != spec.size:
                raise TopicError(f'topic {spec.name!r}: layout is not {spec.label!r}')
            head = tuple(float(v) for v in msg.data[:HEADER_SIZE])
    except (AttributeError, TypeError, ValueError, struct.error) as exc:
        if isinstance(exc, TopicError):
            raise
        raise TopicError(f'topic {spec.name!r}: unreadable header ({exc})') from None
    for f, v, (lo, hi) in zip(LOCKSTEP_FIELDS, head, LOCKSTEP_RANGES):
        if not lo <= v <= hi:
            raise TopicError(f'topic {spec.name!r}: header field {f!r} = {v!r} is outside '
                             f'[{lo:g}, {hi:g}]')
    if not (head[0].is_integer() and head[2].is_integer()):
        raise TopicError(f'topic {spec.name!r}: header k = {head[0]!r}, run = {head[2]!r} '
                         'must be integers')
    return int(head[0]), int(head[2])


_HEAD = struct.Struct('<3d')


def lockstep_qos(depth: int = QOS_DEPTH) -> Any:
    """rclpy QoS of every lockstep topic: reliable, transient-local, keep-last ``depth``.

    Imports rclpy only when called, so this module stays usable without ROS.
    """
    if depth < 1:
        raise ValueError(f'lockstep_qos: depth must be >= 1, got {depth}')
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock_qos(depth: int = QOS_DEPTH) -> Any:
    """rclpy QoS of ``/clock`` between stepper and recorder: reliable, volatile, keep-last
    ``depth`` (a shallow queue drops clock samples when the recorder lags)."""
    if depth < 1:
        raise ValueError(f'clock_qos: depth must be >= 1, got {depth}')
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def markdown_table(specs: Iterable[TopicSpec], direction: Mapping[str, str] | None = None) -> str:
    """Markdown table of topics in the ros2_controllers style, for README/docs.

    Parameters
    ----------
    specs : iterable of TopicSpec
        Topics to list.
    direction : mapping, optional
        Topic name -> e.g. ``'output'``/``'input'`` for a node's own table.

    Returns
    -------
    str
        One row per topic: name, type, fields with units, the plausible range of each
        bounded payload field (the lockstep header's are :data:`LOCKSTEP_RANGES`),
        description.
    """
    rows = ['| topic | type | fields [unit] | plausible ranges | description |',
            '|---|---|---|---|---|']
    for s in specs:
        name = f'`{s.name}`'
        if direction and s.name in direction:
            name += f' ({direction[s.name]})'
        fields = ', '.join(f'{f} [{u}]' for f, u in zip(s.fields, s.units)).replace('|', '\\|')
        start = HEADER_SIZE if s.is_lockstep else 0
        ranges = ', '.join(f'{f} [{lo:g}, {hi:g}]' for f, (lo, hi)
                           in zip(s.fields[start:], s.ranges[start:]) if (lo, hi) != UNBOUNDED)
        desc = s.description.replace('|', '\\|')
        rows.append(f'| {name} | {s.msg_type} | {fields} | {ranges or "finite"} | {desc} |')
    return '\n'.join(rows) + '\n'
