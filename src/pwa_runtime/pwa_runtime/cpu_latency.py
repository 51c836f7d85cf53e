"""The CPU wake-up latency of the host: a PM QoS request for a run, and the idle state.

A lockstep step is a chain of wake-ups (a publish wakes a Fast DDS receive thread, which wakes
the reader's Python thread, in another process, often on the other core). On a virtual
machine whose idle vCPUs halt at once (``cpuidle`` driver ``haltpoll`` with
``guest_halt_poll_ns`` 0, as on the project's VM), every wake-up of an idle core is a VM exit
and an inter-processor interrupt: the graph then spends more CPU on waking than on working
(benchmarks/README.md, session 4). Real-time Linux practice is a PM QoS request on
``/dev/cpu_dma_latency`` (what ``cyclictest`` does by default): while a process holds the
file open with the value ``N`` written to it, the cpuidle governor uses no idle state whose
exit latency exceeds ``N`` microseconds; with 0, an idle core polls instead of halting. The
request ends when the file is closed (or the process dies): nothing on the host persists.

This module never imports rclpy; the launcher holds the request (``scenario --cpu-latency``).
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any

__all__ = ['PM_QOS_DEVICE', 'CpuLatencyError', 'CpuLatencyRequest', 'current_request_us',
           'describe', 'idle_state']

#: the PM QoS device of the CPU wake-up latency (Documentation/power/pm_qos_interface.rst)
PM_QOS_DEVICE = Path('/dev/cpu_dma_latency')
#: the kernel's "no request" value of that device (PM_QOS_CPU_LATENCY_DEFAULT_VALUE)
_NO_REQUEST = 2_000_000_000


class CpuLatencyError(OSError):
    """The request cannot be made (no device, no permission, a bad value)."""


class CpuLatencyRequest:
    """Hold a CPU wake-up latency request of ``us`` microseconds while open.

    ``with CpuLatencyRequest(0): ...`` (or ``open()`` / ``close()``). ``device`` is for tests.
    """

    def __init__(self, us: int, device: Path | str | None = None) -> None:
        if isinstance(us, bool) or not isinstance(us, int) or not 0 <= us < _NO_REQUEST:
            raise CpuLatencyError(f'cpu latency must be an integer number of microseconds in '
                                  f'0 .. {_NO_REQUEST - 1}, got {us!r}')
        self.us = us
        self.device = Path(PM_QOS_DEVICE if device is None else device)
        self._fd: int | None = None

    def open(self) -> CpuLatencyRequest:
        if self._fd is not None:
            return self
        try:
            fd = os.open(self.device, os.O_WRONLY)
        except OSError as exc:
            hint = (' (run as root, or give your user write access to it with a udev rule)'
                    if isinstance(exc, PermissionError) else '')
            raise CpuLatencyError(f'cannot request a CPU latency of {self.us} us: '
                                  f'{self.device}: {exc.strerror}{hint}') from None
        try:
            os.write(fd, struct.pack('=i', self.us))
        except OSError as exc:
            os.close(fd)
            raise CpuLatencyError(f'cannot request a CPU latency of {self.us} us: writing '
                                  f'{self.device}: {exc.strerror}') from None
        self._fd = fd
        return self

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> CpuLatencyRequest:
        return self.open()

    def __exit__(self, *exc: Any) -> None:
        self.close()


def current_request_us(device: Path | str | None = None) -> int | None:
    """The latency in force (the smallest request of any process), None if there is none or
    the device cannot be read."""
    try:
        raw = Path(PM_QOS_DEVICE if device is None else device).read_bytes()[:4]
    except OSError:
        return None
    if len(raw) != 4:
        return None
    value = struct.unpack('=i', raw)[0]
    return None if value >= _NO_REQUEST else value


def _read(path: Path) -> str | None:
    try:
        return path.read_text().strip()
    except OSError:
        return None


def idle_state(sysfs: Path | str = '/sys', device: Path | str | None = None) -> dict[str, Any]:
    """What the host's idle cores do, for run.json and the benchmark: the cpuidle driver and
    governor, CPU 0's idle states (name, exit latency in us, disabled), the guest halt-poll
    window of a ``haltpoll`` guest, and the PM QoS latency in force."""
    root = Path(sysfs)
    cpuidle = root / 'devices/system/cpu/cpuidle'
    states = []
    for d in sorted((root / 'devices/system/cpu/cpu0/cpuidle').glob('state*')):
        lat = _read(d / 'latency')
        states.append({'name': _read(d / 'name'),
                       'latency_us': int(lat) if lat and lat.isdigit() else None,
                       'disabled': _read(d / 'disable') == '1'})
    poll = _read(root / 'module/haltpoll/parameters/guest_halt_poll_ns')
    return {'driver': _read(cpuidle / 'current_driver'),
            'governor': _read(cpuidle / 'current_governor_ro') or _read(
                cpuidle / 'current_governor'),
            'states': states,
            'guest_halt_poll_ns': int(poll) if poll and poll.isdigit() else None,
            'cpu_latency_request_us': current_request_us(device),
            'cpus': len(os.sched_getaffinity(0))}


def describe(state: dict[str, Any]) -> str:
    """One line of :func:`idle_state`."""
    names = ', '.join(f'{s["name"]} ({s["latency_us"]} us{", off" if s["disabled"] else ""})'
                      for s in state['states']) or 'none listed'
    req = state['cpu_latency_request_us']
    poll = state['guest_halt_poll_ns']
    return (f'{state["cpus"]} CPUs, cpuidle {state["driver"]}/{state["governor"]}, states '
            f'{names}' + (f', guest_halt_poll_ns {poll}' if poll is not None else '')
            + f', PM QoS latency request {"none" if req is None else f"{req} us"}')
