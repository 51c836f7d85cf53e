"""What every lockstep node shares at run time (rclpy): creation, spinning, faults, exit.

A node of the graph is a *participant*: an object with an rclpy ``node``, a list ``fast`` of
``(subscription, callback)`` pairs on its lockstep topics, ``tick(now)`` for its wall-clock
timeouts, and ``finished`` / ``exit_code``. :func:`spin` runs one or several participants
(several = composed in one process) until all are finished or the process is signalled:

``mode='fast'`` (default)
    waits on a wait set that holds only the lockstep subscriptions and takes their messages
    itself; the executor (parameter services, everything else) is serviced every
    ``service_period`` seconds. This skips most of the executor's per-message cost. A
    participant with ``waits()`` (the controller) names the subscriptions worth waking for;
    its others are taken on every pass without a wake-up of their own. With several
    participants (composed), a serialised message one of them publishes on a topic another
    subscribes to is handed over in the process (:mod:`pwa_runtime.intra`, as rclcpp's
    intra-process communication does; DDS still carries it to readers outside the loop),
    and its callback runs in the same pass: a step of the chain takes one pass and no DDS
    hop. Without that (``intra_process=False``), once a callback has run in a pass, every
    later subscription of the pass is tried too: the chain's next input is usually there
    (published in that very callback). A participant alone in its process with a
    ``spin_wait`` (seconds; the stepper's parameter) polls its subscriptions that long
    before it sleeps in the wait set: a busy wait that keeps one core.
``mode='executor'``
    plain ``SingleThreadedExecutor.spin_once`` (for comparison; see benchmarks/bench_graph.py).

SIGINT and SIGTERM set a stop flag (rclpy's own handlers are not installed), so the loop
returns within one wait period and the caller closes what it holds (the recorder its bag).
"""

from __future__ import annotations

import faulthandler
import json
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from .params import Param
from .topics import MAX_RUN_ID, RUN_INFO_TOPIC, RUN_STATUS, RunState, lockstep_qos, to_msg

__all__ = ['FaultLog', 'LISTENER_PARAMS', 'RUN_ID_PARAM', 'SpinStats', 'StopFlag',
           'create_node', 'lockstep_publisher', 'lockstep_subscription', 'main_wrapper',
           'publish_run_info', 'publish_status', 'qos_options', 'run_info_text', 'spin',
           'teardown']

#: the run id of every lockstep node (stepper, controller, supervisor, recorder)
RUN_ID_PARAM = Param(
    'run_id', 0, '1', 'run id carried by every lockstep message; 0: the stepper draws one at '
    'start, a listener binds to the run of the first valid message it hears',
    range=(0, MAX_RUN_ID))

#: the parameters of every listener of a run (controller, supervisor, recorder): its run
#: and its input-silence timeouts (pwa_runtime.lockstep.Silence)
LISTENER_PARAMS = (
    RUN_ID_PARAM,
    Param('input_timeout', 10.0, 's', 'wall-clock time without any valid input, once the '
          'run has started, after which the node leaves with exit code 1 (the stepper is '
          'gone)', range=(0.01, 3600.0), dynamic=True),
    Param('first_input_timeout', 120.0, 's', 'wall-clock wait for the first valid input '
          "(longer than the stepper's start_timeout)", range=(0.1, 3600.0)),
)

_WAIT_NS = 20_000_000   # 20 ms: bound of signal and timeout latency
#: while intra-process messages are queued, DDS is polled this often (s): what comes from
#: outside the process (a foreign sender, run_status) waits at most this long
_DDS_POLL_S = 0.005
#: ... and the loop runs the callbacks of local messages for at most this long (s) before
#: it runs the participants' ticks (timeouts, flushes) again
_LOCAL_S = 0.001


class StopFlag:
    """Set by SIGINT/SIGTERM (installed by :meth:`install`)."""

    def __init__(self) -> None:
        self.set = False
        self.signal: int | None = None

    def install(self) -> StopFlag:
        """Route SIGINT and SIGTERM to this flag."""
        def _handler(signum, _frame):
            self.set = True
            self.signal = signum
        signal.signal(signal.SIGINT, _handler)
        signal.signal(signal.SIGTERM, _handler)
        return self


class FaultLog:
    """Counts rejected messages per reason and logs them (first ones, then every 1000th)."""

    def __init__(self, logger: Any) -> None:
        self.logger = logger
        self.count = 0
        self.by_kind: dict[str, int] = {}

    def __call__(self, kind: str, text: str) -> None:
        self.count += 1
        n = self.by_kind.get(kind, 0) + 1
        self.by_kind[kind] = n
        if n <= 5 or n % 1000 == 0:
            self.logger.warning(f'rejected ({kind} #{n}): {text}')


def qos_options() -> Any:
    """``QoSOverridingOptions`` of every lockstep publisher and subscription: history,
    depth, reliability and durability may be overridden with ``--ros-args -p
    qos_overrides./<topic>.<publisher|subscription>.<policy>:=...`` or a parameter file
    (e.g. to match a volatile ``ros2 topic pub``)."""
    from rclpy.qos import QoSPolicyKind
    from rclpy.qos_overriding_options import QoSOverridingOptions

    return QoSOverridingOptions([QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH,
                                 QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY])


def lockstep_publisher(node: Any, msg_type: Any, topic: str, qos: Any = None) -> Any:
    """A publisher with its own :func:`~pwa_runtime.topics.lockstep_qos` profile (rclpy
    applies QoS overrides to the profile object in place: never share one) and
    :func:`qos_options`."""
    return node.create_publisher(msg_type, topic, qos if qos is not None else lockstep_qos(),
                                 qos_overriding_options=qos_options())


def lockstep_subscription(node: Any, msg_type: Any, topic: str, callback: Any,
                          raw: bool = True, qos: Any = None) -> Any:
    """A (raw) subscription with its own lockstep QoS profile and :func:`qos_options`."""
    return node.create_subscription(msg_type, topic, callback,
                                    qos if qos is not None else lockstep_qos(), raw=raw,
                                    qos_overriding_options=qos_options())


def create_node(name: str, context: Any = None, *, sim_time: bool = False,
                parameter_services: bool = True, cli_args: Sequence[str] | None = None) -> Any:
    """An rclpy node; ``use_sim_time`` is an ordinary parameter whose default here is
    ``sim_time`` (``-p use_sim_time:=true`` or a parameter file's value wins). False for
    the lockstep nodes: their logic never reads the ROS clock (every message carries its
    step ``k`` and time ``t``), and a node on sim time takes every /clock sample.

    The node's ``--params-file`` files (its ``cli_args``, else the process's arguments) are
    checked for it (:func:`pwa_runtime.params.check_params_files`: broken YAML, a
    misspelled section); ``node.pwa_spare_params`` holds the names only wildcard sections
    give, for :meth:`~pwa_runtime.params.ParamTable.declare`.
    """
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from .params import check_params_files

    node = Node(name, context=context, start_parameter_services=parameter_services,
                automatically_declare_parameters_from_overrides=False,
                cli_args=list(cli_args) if cli_args is not None else None)
    args = list(cli_args) if cli_args is not None else sys.argv
    try:
        node.pwa_spare_params = check_params_files(args, node.get_name())
        if sim_time and 'use_sim_time' not in node._parameter_overrides:
            node.set_parameters([Parameter('use_sim_time', value=True)])
    except ValueError:
        node.destroy_node()
        raise
    return node


def run_info_text(name: str, parameters: dict[str, Any], run_id: int = 0,
                  topics: Iterable[Any] = (), **extra: Any) -> str:
    """The JSON of a node's ``run_info`` message: ``{"node", "parameters", "run_id",
    "topics"}``; ``topics`` maps each lockstep topic the node publishes to its layout
    ``{"fields": [...], "units": [...], "ranges": [[lo, hi], ...]}`` (an unbounded range
    is written ``-Infinity``/``Infinity``, which Python's ``json`` reads back). ``extra``
    keys are added as they are (the stepper's end-of-run ``timing``)."""
    return json.dumps({'node': name, 'parameters': parameters, 'run_id': int(run_id),
                       'topics': {s.name: s.describe() for s in topics}, **extra},
                      sort_keys=True, default=str)


def publish_run_info(node: Any, parameters: dict[str, Any], run_id: int = 0,
                     topics: Iterable[Any] = ()) -> Any:
    """Publish the node's settings once on ``run_info`` (transient-local) and return the
    publisher (keep it alive for late joiners); see :func:`run_info_text`."""
    from std_msgs.msg import String

    pub = lockstep_publisher(node, String, RUN_INFO_TOPIC, lockstep_qos(depth=20))
    pub.publish(String(data=run_info_text(node.get_name(), parameters, run_id, topics)))
    return pub


def publish_status(pub: Any, k: int, dt: float, state: RunState, steps: int,
                   faults: int, wall_s: float = 0.0, *, run: int) -> None:
    """Publish one ``run_status`` message (:data:`~pwa_runtime.topics.RUN_STATUS`) of run
    ``run``.

    ``wall_s``: wall-clock seconds from step 0 to now (0 if the run never started).
    """
    if not wall_s >= 0.0:   # NaN: never started
        wall_s = 0.0
    pub.publish(to_msg(RUN_STATUS, [float(k), k * dt, float(run), float(int(state)),
                                    float(steps), float(faults), float(wall_s)]))


class SpinStats:
    """Where a spin loop's wall-clock time went (seconds), for the benchmark."""

    def __init__(self) -> None:
        self.wait = 0.0        # blocked in the wait set (waiting for another node / DDS)
        self.take = 0.0        # rcl take + conversion to a Python message
        self.callbacks = 0.0   # node callbacks: checks, core step, publish
        self.executor = 0.0    # executor passes (parameter services, clock, timers)
        self.ticks = 0.0       # timeouts, watchdogs, flushes
        self.wakeups = 0
        self.messages = 0
        self.passes = 0        # loop passes (participants' ticks)
        self.total = 0.0
        self.cpu = 0.0         # CPU time of the whole process (every thread, DDS's too)
        self.cpu_main = 0.0    # CPU time of the spinning (Python) thread
        self.intra_process: dict[str, int] | None = None   # IntraProcess.counts() (composed)
        self.polled = 0        # messages the busy wait caught (a participant's spin_wait)
        self.polling = 0.0     # seconds of busy wait (in ``wait``)

    def as_dict(self) -> dict[str, float]:
        """All figures, plus per-message microseconds."""
        d = dict(vars(self))
        n = max(self.messages, 1)
        for k in ('wait', 'take', 'callbacks', 'executor', 'ticks'):
            d[f'{k}_us_per_message'] = 1e6 * getattr(self, k) / n
        return d


def _wait_ns(parts: Sequence[Any]) -> int:
    """How long the loop may block: :data:`_WAIT_NS`, or less if a participant has a
    deadline sooner (``next_wakeup() -> monotonic time or None``: a paced stepper's next
    step is due then, and a wait that outlasts it makes the step late)."""
    wait = _WAIT_NS
    for p in parts:
        nw = getattr(p, 'next_wakeup', None)
        due = nw() if nw is not None else None
        if due is not None:
            wait = min(wait, max(0, int((due - time.monotonic()) * 1e9)))
    return wait


def spin(participants: Iterable[Any], mode: str = 'fast', stop: StopFlag | None = None,
         service_period: float = 0.05, context: Any = None,
         stats: SpinStats | None = None, intra_process: bool = True) -> SpinStats:
    """Run participants until every one is ``finished``, ``stop`` is set or ROS shuts down.

    Parameters
    ----------
    participants : iterable
        Objects with ``node``, ``fast`` [(subscription, callback)], ``tick(now)``,
        ``finished``.
    mode : {'fast', 'executor'}
        See the module docstring.
    stop : StopFlag, optional
        Signal flag; the loop returns when it is set.
    service_period : float
        Seconds between executor passes in fast mode.
    context : rclpy.Context, optional
        The context the nodes live in (default: the global one).
    stats : SpinStats, optional
        Accumulates where the time goes (returned).
    intra_process : bool
        With several participants in fast mode: hand serialised messages between them
        without DDS (:class:`pwa_runtime.intra.IntraProcess`); False sends every message
        through DDS.
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    parts = list(participants)
    for p in parts:   # who else runs in this loop (a lingering stepper needs not wait for them)
        try:
            p.loop_peers = parts
        except AttributeError:
            pass
    if mode not in ('fast', 'executor'):
        raise ValueError(f"spin: mode must be 'fast' or 'executor', got {mode!r}")
    ctx = context if context is not None else parts[0].node.context
    executor = SingleThreadedExecutor(context=ctx)
    for p in parts:
        executor.add_node(p.node)
    local = len(parts) > 1
    bus = None

    def _handles():
        nonlocal bus
        subs = [(sub, cb) for p in parts for sub, cb in p.fast]
        ws = _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0, ctx.handle) if subs else None
        if local and intra_process and mode == 'fast' and subs:
            from .intra import IntraProcess

            bus = IntraProcess([p.node for p in parts], subs, bus)
        # (rcl handle, its pointer, type, raw, callback, subscription, local reader): the
        # pointer is what get_ready_entities returns, read once here (a pybind11 property
        # call per pass)
        handles = [(sub.handle, sub.handle.pointer, sub.msg_type, sub.raw, cb, sub,
                    bus.reader(sub) if bus is not None else None)
                   for sub, cb in subs]
        # a participant may name the subscriptions worth waking for now (``waits()`` -> a
        # set of subscriptions, or None for all): its others are still taken on every pass,
        # but their messages no longer wake the loop (the controller wakes for the input of
        # a step that comes last, not for both: one wake-up per step fewer)
        choosers = [(p.waits, frozenset(sub for sub, _cb in p.fast)) for p in parts
                    if getattr(p, 'waits', None) is not None]
        always = frozenset(sub for p in parts if getattr(p, 'waits', None) is None
                           for sub, _cb in p.fast)
        return ws, handles, len(subs), choosers, always

    ws, handles, n_fast, choosers, always = _handles()
    # a participant that need not answer within a step (the recorder) sets batch_period:
    # the loop then sleeps that long after each pass and drains every queue it finds ready,
    # instead of waking once per message (honoured only if every participant sets it)
    batch = min(float(getattr(p, 'batch_period', 0.0) or 0.0) for p in parts) if parts else 0.0
    # a participant alone in its process may busy-wait for its input (``spin_wait``:
    # seconds, 0 = sleep at once); in a shared loop its input is another's callback
    spinner = (parts[0] if len(parts) == 1 and mode == 'fast'
               and hasattr(parts[0], 'spin_wait') else None)
    last_service = last_poll = 0.0
    st = stats if stats is not None else SpinStats()
    clock = time.perf_counter
    t_start = clock()
    cpu_start, main_start = time.process_time(), time.thread_time()
    try:
        while ctx.ok() and not (stop is not None and stop.set):
            t0 = clock()
            now = time.monotonic()
            st.passes += 1
            for p in parts:
                p.tick(now)
            t1 = clock()
            st.ticks += t1 - t0
            if all(p.finished for p in parts):
                break
            if sum(len(p.fast) for p in parts) != n_fast:   # a participant subscribed late
                ws, handles, n_fast, choosers, always = _handles()
            if mode == 'executor' or ws is None:
                executor.spin_once(timeout_sec=_wait_ns(parts) * 1e-9)
                st.executor += clock() - t1
                continue
            if now - last_service >= service_period:
                executor.spin_once(timeout_sec=0.0)
                last_service = time.monotonic()
                t2 = clock()
                st.executor += t2 - t1
                t1 = t2
            # local messages waiting (intra-process): their callbacks run now, and DDS is
            # polled only every _DDS_POLL_S, or on every pass while DDS copies of them are
            # due (a reader outside listens: the loop's own DDS queues are drained as they
            # would be without intra-process delivery). Such a poll takes from every
            # subscription without a wait set: a take from an empty queue costs ~0.5 us,
            # a wait with nothing ready 75-100 us here even with a zero timeout (the thread
            # still sleeps in a futex wait; benchmarks/bench_wait.py), a step's worth
            pending = bus is not None and bus.pending()
            polled = (not pending or now - last_poll >= _DDS_POLL_S
                      or bus.copies_due())
            wanted = None
            ready: set | None = set()
            early = None
            if polled and not pending and spinner is not None:
                # a participant expecting its input within a step (a stepper whose
                # measurement is out) polls for it before sleeping in the wait set: on a
                # host whose idle CPUs sleep deeply the sleep's wake-up is what the chain
                # waits for most (benchmarks/README.md, session 7); one core busy meanwhile
                budget = spinner.spin_wait
                if budget > 0:
                    t_end = t1 + budget
                    while early is None:
                        for hd in handles:
                            got = hd[0].take_message(hd[2], hd[3])
                            if got is not None:
                                early = (hd[1], got)
                                break
                        if clock() >= t_end:
                            break
                    t2 = clock()
                    st.polling += t2 - t1
                    st.wait += t2 - t1
                    t1 = t2
            if early is not None:
                ready = None     # the one caught, then every subscription is tried
                last_poll = now
                st.wakeups += 1
                st.polled += 1
            elif polled and pending:
                ready = None     # every subscription is tried
                last_poll = now
                bus.outside()
                st.wakeups += 1
            elif polled:
                ws.clear_entities()
                if choosers:
                    wanted = set(always)
                    for waits, own in choosers:
                        w = waits()
                        wanted |= own if w is None else w
                for h, _ptr, _t, _r, _cb, sub, _rd in handles:
                    if wanted is None or sub in wanted:
                        ws.add_subscription(h)
                ws.wait(_wait_ns(parts))
                ready = set(ws.get_ready_entities('subscription'))
                last_poll = now
                if bus is not None:
                    bus.outside()
                st.wait += clock() - t1
                if ready:
                    st.wakeups += 1
                elif wanted is None:
                    continue
            sweep = False
            for h, ptr, msg_type, raw, cb, sub, reader in handles:
                if polled and (ready is None or ptr in ready or sweep
                               or (wanted is not None and sub not in wanted)):
                    while True:
                        t3 = clock()
                        if early is not None and early[0] == ptr:
                            got, early = early[1], None
                        else:
                            got = h.take_message(msg_type, raw)
                        t4 = clock()
                        st.take += t4 - t3
                        if got is None:
                            break
                        if reader is not None and reader.is_copy(got[0]):
                            continue    # the DDS copy of a message delivered locally
                        st.messages += 1
                        cb(got[0])
                        st.callbacks += clock() - t4
                        # several participants (composed, no intra-process delivery): what
                        # this callback published may be the input of a later one; take it
                        # in this pass instead of waiting again (one pass per step along
                        # the chain, not three)
                        sweep = local and bus is None
                        if not batch:
                            break
            if bus is not None:
                # handed over in this process (pwa_runtime.intra): the chain runs on its
                # own messages for up to _LOCAL_S before the ticks and DDS come round again
                t4 = clock()
                n = bus.run(t4 + _LOCAL_S, clock)
                if n:
                    st.messages += n
                    st.callbacks += clock() - t4
            if batch and not (stop is not None and stop.set):
                t5 = clock()
                time.sleep(batch)
                st.wait += clock() - t5
        st.total = clock() - t_start
        st.cpu = time.process_time() - cpu_start
        st.cpu_main = time.thread_time() - main_start
        if bus is not None:
            st.intra_process = bus.counts()
        return st
    finally:
        if bus is not None:
            bus.close()
        for p in parts:
            executor.remove_node(p.node)
        executor.shutdown(timeout_sec=0.0)


def main_wrapper(build: Callable[[Any, StopFlag], Sequence[Any]], args: Sequence[str] | None,
                 spin_mode: Callable[[Sequence[Any]], str] | None = None, *,
                 table: Any = None, about: str = '', intra_process: bool = True) -> int:
    """The ``main()`` of a lockstep executable: init, build participants, spin, clean up.

    ``build(context, stop) -> participants``; ``spin_mode(participants) -> 'fast'|'executor'``.
    Returns the process exit code: the largest ``exit_code`` of the participants, 130 after
    SIGINT/SIGTERM with a participant unfinished, 2 for a bad parameter (message printed).
    ``-h``/``--help`` before ``--ros-args`` prints ``about`` (its first paragraph) and the
    parameters of ``table`` (a :class:`~pwa_runtime.params.ParamTable`) and returns 0, with
    no node created (the recorder would have opened a bag). ``intra_process``: see
    :func:`spin` (several participants: a container).
    """
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.signals import SignalHandlerOptions

    from .params import load_params_file, params_files

    argv = list(sys.argv if args is None else args)
    own = argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:]
    if table is not None and ('-h' in own or '--help' in own):
        first = (about.strip().split('\n\n')[0].replace('\n', ' ').replace('``', '')
                 if about else '')
        print(f'usage: {table.node} [--ros-args [-p NAME:=VALUE]... [--params-file FILE]'
              f'... [-r __ns:=/NS] [-r __node:=NAME]]\n' + (f'\n{first}\n' if first else '')
              + '\nparameters:\n' + table.help_text())
        return 0
    try:
        for path in params_files(argv):
            load_params_file(path)   # rcl would fail on it with a traceback
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    ctx = rclpy.Context()
    try:
        rclpy.init(args=argv, context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - rcl's argument errors: one line, exit 2
        print(f'error: bad command-line arguments: {str(exc).splitlines()[0]}',
              file=sys.stderr)
        return 2
    stop = StopFlag().install()
    parts: Sequence[Any] = ()
    code = 0
    try:
        try:
            parts = build(ctx, stop)
        except (ValueError, ParameterException) as exc:
            print(f'error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}',
                  file=sys.stderr)
            return 2
        mode = spin_mode(parts) if spin_mode is not None else 'fast'
        st = spin(parts, mode=mode, stop=stop, context=ctx, intra_process=intra_process)
        if parts:
            d = st.as_dict()
            parts[0].node.get_logger().info(
                'spin ({}): {:.2f} s total, wait {:.2f} s, take {:.2f} s, callbacks {:.2f} s, '
                'executor {:.2f} s, {} messages, {} wakeups, cpu {:.2f} s (main thread '
                '{:.2f} s){}{}'.format(
                    mode, d['total'], d['wait'], d['take'], d['callbacks'], d['executor'],
                    d['messages'], d['wakeups'], d['cpu'], d['cpu_main'],
                    '' if not d['polled'] and not d['polling'] else
                    '; busy wait: {} messages caught in {:.2f} s'.format(
                        d['polled'], d['polling']),
                    '' if not d.get('intra_process') else
                    '; intra-process: {local_messages} local messages, {dds_copies_sent} '
                    'also written to DDS, {dds_copies_dropped} DDS copies dropped'.format(
                        **d['intra_process'])))
        # close() waits are bounded (acknowledgements, the recorder's bag): if it still
        # hangs, the node's log gets every thread's stack (the launcher then escalates)
        faulthandler.dump_traceback_later(CLOSE_DIAGNOSE_S, exit=False)
        try:
            for p in parts:
                close = getattr(p, 'close', None)
                if close is not None:
                    close()
        finally:
            faulthandler.cancel_dump_traceback_later()
        codes = [int(getattr(p, 'exit_code', 0)) for p in parts]
        code = max(codes) if codes else 0
        if stop.set and not all(p.finished for p in parts):
            code = max(code, 130)
    finally:
        teardown(parts, ctx, code)
    return code


#: seconds close() may take before the node's log gets every thread's stack
CLOSE_DIAGNOSE_S = 10.0
#: seconds the DDS teardown (destroy_node, shutdown) may take before the process leaves
TEARDOWN_S = 3.0
#: seconds after that before faulthandler's watchdog (no GIL needed) ends a process whose
#: teardown or finalisation hangs in a C call that holds the GIL
LAST_RESORT_S = 2.0


def _one_cpu() -> None:
    """Every thread of this process onto one CPU of its set, for the DDS teardown.

    What a hung teardown showed under gdb (a supervisor, session 7): the main thread in
    Fast DDS 2.14's participant deletion (``rmw_destroy_node`` -> ``destroy_participant``
    -> ``DomainParticipant::set_listener(nullptr)``), looping on the clock while it waits
    for a discovery callback to end; that callback (``onReaderDiscovery``: another node's
    reader went away meanwhile) blocked on a mutex in another thread. Our reading: the
    loop re-takes the mutex before the woken thread, on the other CPU of a VM with slow
    wake-ups, ever gets it (a live-lock). With every thread on one CPU the woken thread
    runs while the looping one is off the CPU. E.4.1 runs of 1 s, tuned: 3 of 182 hung
    without this, 0 of 220 with it. Best effort: nothing changes where the affinity cannot
    be set.
    """
    import os

    try:
        cpu = min(os.sched_getaffinity(0))
        for tid in os.listdir('/proc/self/task'):
            try:
                os.sched_setaffinity(int(tid), {cpu})
            except OSError:
                pass
    except (AttributeError, OSError, ValueError):
        pass


def teardown(parts: Sequence[Any], ctx: Any, code: int, timeout: float = TEARDOWN_S,
             last_resort: bool = True) -> None:
    """Destroy the participants' nodes and shut ``ctx`` down; if that takes longer than
    ``timeout`` s, print where every thread is and leave the process with ``code``.

    By then the node's work is done (its close() has run: batches acknowledged, the bag
    closed), and a DDS teardown that hangs (seen once in a full CI run: a supervisor that
    had logged its end of run still ran 15 s later, until the launcher's SIGKILL) must not
    turn a finished run into a killed node.

    The guard is a Python thread: it cannot run while a hung C call holds the GIL (seen
    again in session 6, with nothing in the log). So the process also arms faulthandler's
    own watchdog thread, which needs no GIL: if it is still alive ``LAST_RESORT_S`` after
    the guard's deadline (the teardown, or the interpreter's finalisation after it, hung),
    every thread's stack goes to stderr and the process leaves with exit code 1.

    Before the participants go, every thread moves onto one CPU (:func:`_one_cpu`: what
    the hangs were, and why one CPU ends them)."""
    import os
    import threading

    if last_resort:
        faulthandler.dump_traceback_later(timeout + LAST_RESORT_S, exit=True)

    def _leave() -> None:
        print(f'error: the DDS teardown (destroy_node, shutdown) took more than {timeout:g} '
              f's; leaving with exit code {code}. Where every thread was:', file=sys.stderr,
              flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stderr.flush()
        os._exit(code)

    guard = threading.Timer(timeout, _leave)
    guard.daemon = True
    guard.start()
    _one_cpu()
    try:
        for p in parts:
            try:
                p.node.destroy_node()
            except Exception:  # noqa: BLE001 - best effort at exit
                pass
        if ctx is not None:
            import rclpy

            rclpy.try_shutdown(context=ctx)
    finally:
        guard.cancel()
