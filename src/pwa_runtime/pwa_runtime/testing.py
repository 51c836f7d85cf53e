"""Test helpers shared by every package's tests (no rclpy import at module level)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
from collections.abc import Iterator

__all__ = ['isolated_ros_domain']

_LOCK_DIR = '/tmp/pwa_hybrid_domains'


@contextlib.contextmanager
def isolated_ros_domain() -> Iterator[int]:
    """Hold a ROS_DOMAIN_ID no other test on this machine holds, localhost discovery only.

    Sets ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in ``os.environ``
    (child processes inherit them) for the duration, and restores them afterwards. The id is
    locked with ``flock`` on ``/tmp/pwa_hybrid_domains/<id>.lock``; ids 101-230 are used, so
    they never collide with the per-session id (1-100) that ``scripts/ws.sh test`` holds.
    """
    os.makedirs(_LOCK_DIR, exist_ok=True)
    ids = list(range(101, 231))
    random.shuffle(ids)
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    for dom in ids:
        fd = os.open(f'{_LOCK_DIR}/{dom}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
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
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise RuntimeError('isolated_ros_domain: every ROS_DOMAIN_ID in 101..230 is taken')
