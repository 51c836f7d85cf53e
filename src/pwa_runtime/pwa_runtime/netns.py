"""Network namespaces as test hosts: a switch with one link per host (Linux, root, iproute2).

Each host is a network namespace with one interface ``eth0`` on a private link-local subnet
(``169.254.213.0/24`` by default, which never leaves the namespaces this module makes) and a
multicast route, so DDS discovery with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` finds the other
hosts as it would on a lab network. The hosts are joined by a bridge in a namespace of its own
(the switch); :meth:`Hosts.link` sets one host's port on the switch up or down, which cuts
that host off from every other host, as a pulled cable does.

>>> with Hosts(['rig', 'ctl', 'rec']) as hosts:
...     subprocess.run(hosts.prefix('rig') + ['python3', '-c', 'print(1)'])
...     hosts.link('ctl', up=False)

Everything is created and removed by the context manager; names carry the process id, so
runs in parallel do not collide.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence

__all__ = ['Hosts', 'NetnsError', 'available']


class NetnsError(RuntimeError):
    """A namespace command failed (the text holds the command and its output)."""


def available() -> str:
    """'' if namespaces can be made here, else why not (not root, no ``ip``)."""
    if shutil.which('ip') is None:
        return 'iproute2 (ip) is not installed'
    if os.geteuid() != 0:
        return 'network namespaces need root'
    return ''


def _ip(*args: str) -> None:
    r = subprocess.run(['ip', *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise NetnsError(f'ip {" ".join(args)}: {r.stderr.strip() or r.stdout.strip()}')


class Hosts:
    """Namespaces ``<tag>-<name>`` joined by a bridge in ``<tag>-sw`` (a context manager).

    Parameters
    ----------
    names : sequence of str
        Host names (short: they become part of interface names).
    subnet : str
        The first three octets of the hosts' /24 (host i gets ``.i+1``).
    tag : str, optional
        Prefix of the namespace names (default ``pwa<pid>``).
    """

    def __init__(self, names: Sequence[str], subnet: str = '169.254.213',
                 tag: str | None = None) -> None:
        if len(set(names)) != len(names) or not names:
            raise ValueError(f'Hosts: names must be unique and non-empty, got {list(names)}')
        self.names = list(names)
        self.subnet = subnet
        self.tag = tag or f'pwa{os.getpid() % 100000}'
        self.switch = f'{self.tag}-sw'
        self.address = {n: f'{subnet}.{i + 1}' for i, n in enumerate(self.names)}
        self._made: list[str] = []

    def ns(self, name: str) -> str:
        """The namespace of host ``name``."""
        if name not in self.address:
            raise KeyError(f'no host {name!r} (hosts: {", ".join(self.names)})')
        return f'{self.tag}-{name}'

    def prefix(self, name: str) -> list[str]:
        """Command prefix that runs a program on host ``name``."""
        return ['ip', 'netns', 'exec', self.ns(name)]

    def _port(self, name: str) -> str:
        return f'{self.tag[-6:]}p{self.names.index(name)}'

    def __enter__(self) -> Hosts:
        why = available()
        if why:
            raise NetnsError(why)
        try:
            _ip('netns', 'add', self.switch)
            self._made.append(self.switch)
            sw = ['netns', 'exec', self.switch, 'ip']
            _ip(*sw, 'link', 'add', 'br0', 'type', 'bridge')
            _ip(*sw, 'link', 'set', 'br0', 'up')
            for i, name in enumerate(self.names):
                ns, port, end = self.ns(name), self._port(name), f'{self.tag[-6:]}h{i}'
                _ip('netns', 'add', ns)
                self._made.append(ns)
                _ip('link', 'add', end, 'type', 'veth', 'peer', 'name', port)
                _ip('link', 'set', end, 'netns', ns)
                _ip('link', 'set', port, 'netns', self.switch)
                _ip(*sw, 'link', 'set', port, 'master', 'br0')
                _ip(*sw, 'link', 'set', port, 'up')
                h = ['netns', 'exec', ns, 'ip']
                _ip(*h, 'link', 'set', 'lo', 'up')
                _ip(*h, 'link', 'set', end, 'name', 'eth0')
                _ip(*h, 'addr', 'add', f'{self.address[name]}/24', 'dev', 'eth0')
                _ip(*h, 'link', 'set', 'eth0', 'up', 'multicast', 'on')
                _ip(*h, 'route', 'add', '224.0.0.0/4', 'dev', 'eth0')
        except BaseException:
            self.close()
            raise
        return self

    def link(self, name: str, up: bool) -> None:
        """Set host ``name``'s port on the switch up or down (down = cable pulled)."""
        _ip('netns', 'exec', self.switch, 'ip', 'link', 'set', self._port(name),
            'up' if up else 'down')

    def close(self) -> None:
        """Delete every namespace made (their veth ends go with them)."""
        for ns in reversed(self._made):
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)
        self._made.clear()

    def __exit__(self, *exc) -> None:
        self.close()
