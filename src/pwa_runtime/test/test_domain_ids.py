"""isolated_ros_domain: ids safe on Linux, exclusive between holders, domain_coordinator-aware."""

import os
import socket

import pytest

from pwa_runtime.testing import COORDINATOR_PORT_BASE, TEST_DOMAIN_IDS, isolated_ros_domain

# ROS 2 docs, "The ROS_DOMAIN_ID": on Linux, ids 0-101 and 215-232 keep DDS ports out of the
# ephemeral port range 32768-60999.
SAFE_IDS = set(range(0, 102)) | set(range(215, 233))


def test_every_test_id_is_safe_and_disjoint_from_the_ws_session_ids():
    assert set(TEST_DOMAIN_IDS) <= SAFE_IDS
    assert set(TEST_DOMAIN_IDS).isdisjoint(range(215, 233))  # scripts/ws.sh's session ids
    assert 0 not in TEST_DOMAIN_IDS


def test_two_holders_never_share_an_id_and_the_env_is_restored():
    before = os.environ.get('ROS_DOMAIN_ID')
    with isolated_ros_domain() as a, isolated_ros_domain() as b:
        assert a != b and {a, b} <= set(TEST_DOMAIN_IDS)
        assert os.environ['ROS_DOMAIN_ID'] == str(b)
        assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert os.environ.get('ROS_DOMAIN_ID') == before


def test_held_id_is_reserved_the_domain_coordinator_way():
    # domain_coordinator.domain_id() takes id d only if it can bind TCP port 32768 + d
    with isolated_ros_domain() as dom:
        probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        with pytest.raises(OSError):
            probe.bind(('', COORDINATOR_PORT_BASE + dom))
        probe.close()
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    probe.bind(('', COORDINATOR_PORT_BASE + dom))  # released afterwards
    probe.close()
