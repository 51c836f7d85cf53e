"""Helpers for tests of lockstep nodes: a private ROS context and a scripted peer (rclpy).

>>> with ros_context() as ctx:
...     plant = PlantNode(ctx, ['--ros-args', '-p', 't_end:=0.01'])
...     peer = Peer(ctx, listen=('measurement', 'run_status'), publish=('command',),
...                 react=answer_each_measurement)
...     run(ctx, [plant, peer], timeout=20.0)

Only tests import this module.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from .topics import cdr_layout, lockstep_qos

__all__ = ['NodeProcess', 'Peer', 'ros_context', 'run', 'spin_until']


@contextlib.contextmanager
def ros_context() -> Iterator[Any]:
    """An initialised private ``rclpy.Context`` in an isolated ROS domain."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from .testing import isolated_ros_domain

    with isolated_ros_domain():
        ctx = rclpy.Context()
        rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
        try:
            yield ctx
        finally:
            rclpy.try_shutdown(context=ctx)


class Peer:
    """A scripted participant: records every message it hears, answers through ``react``.

    Parameters
    ----------
    context : rclpy.Context
    listen : iterable of str
        Float64MultiArray topics to record (raw; decoded with their own labels).
    publish : iterable of str
        Topics it may publish on (``self.send(topic, values_or_bytes)``).
    react : callable, optional
        ``react(peer, topic, labels, data)`` after each message heard.
    start : callable, optional
        ``start(peer)`` once, at the first tick where ``ready(peer)`` is true.
    ready : callable, optional
        Default: every publisher has a matched subscription.
    until : callable, optional
        ``until(peer) -> bool``: finished (default: a run_status message was heard).
    """

    def __init__(self, context: Any, listen: Iterable[str] = (), publish: Iterable[str] = (),
                 react: Callable | None = None, start: Callable | None = None,
                 ready: Callable | None = None, until: Callable | None = None,
                 name: str = 'peer') -> None:
        from rclpy.node import Node
        from std_msgs.msg import Float64MultiArray

        self.node = Node(name, context=context, start_parameter_services=False)
        qos = lockstep_qos()
        self.pubs = {t: self.node.create_publisher(Float64MultiArray, t, qos) for t in publish}
        self.heard: dict[str, list[np.ndarray]] = defaultdict(list)
        self.labels: dict[str, tuple[str, ...]] = {}
        self.fast = []
        for t in listen:
            cb = self._callback(t)
            sub = self.node.create_subscription(Float64MultiArray, t, cb, qos, raw=True)
            self.fast.append((sub, cb))
        self.react = react
        self._start = start
        self._ready = ready or (lambda p: all(pub.get_subscription_count() >= 1
                                              for pub in p.pubs.values()))
        self._until = until or (lambda p: bool(p.heard.get('run_status')))
        self.started = False
        self.finished = False
        self.exit_code = 0
        self.state: dict[str, Any] = {}

    def _callback(self, topic: str):
        def cb(raw: bytes) -> None:
            labels, count, pos = cdr_layout(raw)
            data = np.frombuffer(raw, dtype='<f8', count=count, offset=pos).copy()
            self.labels[topic] = labels
            self.heard[topic].append(data)
            if self.react is not None:
                self.react(self, topic, labels, data)
        return cb

    def send(self, topic: str, msg: Any) -> None:
        """Publish a message object or serialised bytes."""
        self.pubs[topic].publish(msg)

    def tick(self, now: float) -> None:
        if not self.started and self._ready(self):
            self.started = True
            if self._start is not None:
                self._start(self)
        if self._until(self):
            self.finished = True


def run(context: Any, parts: list, timeout: float = 30.0, **spin_kw: Any) -> None:
    """Spin ``parts`` until all are finished; ``TimeoutError`` after ``timeout`` s.
    ``spin_kw``: more arguments of :func:`pwa_runtime.node.spin` (``stats``,
    ``service_period``)."""
    from .node import spin

    class _Deadline:
        def __init__(self) -> None:
            self.t_end = time.monotonic() + timeout

        @property
        def set(self) -> bool:
            return time.monotonic() > self.t_end

    spin(parts, stop=_Deadline(), context=context, **spin_kw)
    left = [type(p).__name__ for p in parts if not p.finished]
    if left:
        raise TimeoutError(f'graph test did not finish within {timeout:g} s: unfinished {left}')


class NodeProcess:
    """A node executable started by hand (``subprocess``), its output kept in a file.

    Parameters
    ----------
    path : str
        The executable (``install/<pkg>/lib/<pkg>/<exe>``).
    args : iterable of str
        Its arguments (``--ros-args ...``).
    """

    def __init__(self, path: str, *args: str) -> None:
        self.path = path
        self._out = tempfile.TemporaryFile(mode='w+')
        self.proc = subprocess.Popen([path, *args], stdout=self._out, stderr=subprocess.STDOUT,
                                     env=os.environ.copy(), text=True)

    def wait(self, timeout: float) -> int:
        """Exit code; kills the process and raises ``TimeoutError`` after ``timeout`` s."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise TimeoutError(f'{os.path.basename(self.path)} did not exit within '
                               f'{timeout:g} s; output:\n{self.output()[-3000:]}') from None

    def signal(self, signum: int = signal.SIGTERM) -> None:
        """Send ``signum`` if the process still runs."""
        if self.proc.poll() is None:
            self.proc.send_signal(signum)

    def kill(self) -> None:
        """SIGKILL (if it still runs) and reap."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)

    def output(self) -> str:
        """Everything it printed so far."""
        self._out.flush()
        self._out.seek(0)
        return self._out.read()

    def __enter__(self) -> NodeProcess:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.kill()
        self._out.close()


def spin_until(context: Any, parts: list, done: Callable[[], bool],
               timeout: float = 30.0) -> None:
    """Spin ``parts`` until ``done()``; ``TimeoutError`` after ``timeout`` s."""
    from .node import spin

    class _Stop:
        def __init__(self) -> None:
            self.t_end = time.monotonic() + timeout

        @property
        def set(self) -> bool:
            return done() or time.monotonic() > self.t_end

    spin(parts, stop=_Stop(), context=context)
    if not done():
        raise TimeoutError(f'condition not reached within {timeout:g} s')
