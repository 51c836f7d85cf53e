"""Test helpers shared by every package's tests (no rclpy import at module level)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import socket
from collections.abc import Iterator

__all__ = ['isolated_ros_domain']

_LOCK_DIR = '/tmp/pwa_hybrid_domains'
# Safe ROS_DOMAIN_IDs on Linux (ROS 2 docs, Concepts, "The ROS_DOMAIN_ID"): 0-101 and 215-232
# keep every DDS port of a domain out of the ephemeral port range 32768-60999, where the kernel
# may hand a DDS port to any outgoing connection. 0 is everyone's default, so tests take 1-101;
# scripts/ws.sh test holds one id of 215-232 for its whole session (disjoint by construction).
TEST_DOMAIN_IDS = range(1, 102)
# domain_coordinator (ros2/ament_cmake_ros; PyPI ros-jazzy-domain-coordinator 0.12.0, which
# launch_testing uses) reserves id d by binding TCP port 32768 + d. We bind that port as well,
# so a domain_coordinator user on this machine never gets an id a test of ours holds, and we
# skip the ids it holds.
COORDINATOR_PORT_BASE = 32768


def _reserve_coordinator_port(dom: int) -> socket.socket | None:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        s.bind(('', COORDINATOR_PORT_BASE + dom))
    except OSError:
        s.close()
        return None
    return s


@contextlib.contextmanager
def isolated_ros_domain() -> Iterator[int]:
    """Hold a ROS_DOMAIN_ID no other test on this machine holds, localhost discovery only.

    Sets ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in ``os.environ``
    (child processes inherit them) for the duration, and restores them afterwards. The id is
    one of ``TEST_DOMAIN_IDS`` (1-101, safe on Linux), locked with ``flock`` on
    ``/tmp/pwa_hybrid_domains/<id>.lock`` (shared with ``scripts/ws.sh``) and reserved the
    ``domain_coordinator`` way (TCP port 32768 + id bound) for as long as it is held.
    """
    os.makedirs(_LOCK_DIR, exist_ok=True)
    ids = list(TEST_DOMAIN_IDS)
    random.shuffle(ids)
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    for dom in ids:
        fd = os.open(f'{_LOCK_DIR}/{dom}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        port = _reserve_coordinator_port(dom)
        if port is None:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            continue
        try:
            os.environ['ROS_DOMAIN_ID'] = str(dom)
            os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
            yield dom
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            port.close()
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise RuntimeError(f'isolated_ros_domain: every ROS_DOMAIN_ID in {TEST_DOMAIN_IDS.start}..'
                       f'{TEST_DOMAIN_IDS.stop - 1} is taken (flock or domain_coordinator port)')
