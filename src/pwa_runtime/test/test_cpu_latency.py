"""The PM QoS CPU latency request and the host's idle state (pwa_runtime.cpu_latency): the
bytes written, the release on close, one-line errors, the sysfs reading; and, where the
test may write /dev/cpu_dma_latency (root), the kernel's own account of the request."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest

from pwa_runtime import cpu_latency as cl


def test_request_writes_the_microseconds_and_holds_the_file_until_closed(tmp_path):
    dev = tmp_path / 'cpu_dma_latency'
    dev.write_bytes(b'')
    req = cl.CpuLatencyRequest(25, device=dev)
    assert not req.held
    with req:
        assert req.held
        assert struct.unpack('=i', dev.read_bytes()) == (25,)
        fd = req._fd
        os.fstat(fd)   # open
    assert not req.held
    with pytest.raises(OSError):
        os.fstat(fd)   # closed: the kernel drops the request with the last close


@pytest.mark.parametrize('bad', [-1, 2_000_000_000, 1.5, True, '0'])
def test_a_bad_latency_is_refused_with_the_value(bad):
    with pytest.raises(cl.CpuLatencyError, match='microseconds') as exc:
        cl.CpuLatencyRequest(bad)
    assert repr(bad) in str(exc.value)


def test_a_missing_device_is_one_line_naming_it(tmp_path):
    dev = tmp_path / 'nowhere' / 'cpu_dma_latency'
    with pytest.raises(cl.CpuLatencyError) as exc:
        cl.CpuLatencyRequest(0, device=dev).open()
    msg = str(exc.value)
    assert str(dev) in msg and '0 us' in msg and '\n' not in msg


def test_current_request_reads_the_value_in_force(tmp_path):
    dev = tmp_path / 'dev'
    dev.write_bytes(struct.pack('=i', 7))
    assert cl.current_request_us(dev) == 7
    dev.write_bytes(struct.pack('=i', 2_000_000_000))   # the kernel's "no request"
    assert cl.current_request_us(dev) is None
    assert cl.current_request_us(tmp_path / 'missing') is None


def test_idle_state_of_a_haltpoll_guest(tmp_path):
    sysfs = tmp_path / 'sys'
    idle = sysfs / 'devices/system/cpu/cpuidle'
    idle.mkdir(parents=True)
    (idle / 'current_driver').write_text('haltpoll\n')
    (idle / 'current_governor_ro').write_text('haltpoll\n')
    for i, (name, lat, off) in enumerate([('POLL', 0, 0), ('haltpoll idle', 1, 0)]):
        d = sysfs / f'devices/system/cpu/cpu0/cpuidle/state{i}'
        d.mkdir(parents=True)
        (d / 'name').write_text(name + '\n')
        (d / 'latency').write_text(f'{lat}\n')
        (d / 'disable').write_text(f'{off}\n')
    params = sysfs / 'module/haltpoll/parameters'
    params.mkdir(parents=True)
    (params / 'guest_halt_poll_ns').write_text('0\n')
    dev = tmp_path / 'dev'
    dev.write_bytes(struct.pack('=i', 0))
    st = cl.idle_state(sysfs, device=dev)
    assert st['driver'] == 'haltpoll' and st['governor'] == 'haltpoll'
    assert st['states'] == [{'name': 'POLL', 'latency_us': 0, 'disabled': False},
                            {'name': 'haltpoll idle', 'latency_us': 1, 'disabled': False}]
    assert st['guest_halt_poll_ns'] == 0 and st['cpu_latency_request_us'] == 0
    line = cl.describe(st)
    assert 'haltpoll/haltpoll' in line and 'POLL (0 us)' in line
    assert 'guest_halt_poll_ns 0' in line and 'request 0 us' in line
    empty = cl.idle_state(tmp_path / 'no-sys', device=tmp_path / 'none')
    assert empty['states'] == [] and empty['driver'] is None
    assert 'none listed' in cl.describe(empty)


@pytest.mark.skipif(not os.access(cl.PM_QOS_DEVICE, os.W_OK),
                    reason='needs write access to /dev/cpu_dma_latency (root)')
def test_the_kernel_holds_the_request_while_the_file_is_open():
    before = cl.current_request_us()
    with cl.CpuLatencyRequest(0):
        assert cl.current_request_us() == 0
    assert cl.current_request_us() == before
    assert Path(cl.PM_QOS_DEVICE).exists()
