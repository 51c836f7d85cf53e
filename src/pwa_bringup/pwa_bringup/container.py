"""``container``: several nodes of a graph in one process, one spin loop.

What a component container is to C++ nodes (``rclcpp_components``' ``component_container``
with ``use_intra_process_comms``), for the lockstep nodes of this workspace: the nodes are
built in one process and spun by one loop (:func:`pwa_runtime.node.spin`), and the lockstep
messages between them are handed over inside the process (:mod:`pwa_runtime.intra`); DDS
still carries them to every reader outside (the recorder in its own process, ``ros2 bag
record``).

    container --params-file FILE --run-id N [--bag DIR] [--intra-process on|off]
              [--remap NODE:FROM:=TO]... NODE=EXECUTABLE [NODE=EXECUTABLE]...

The launcher starts one per ``scenario --container NODE,NODE,...`` (the lockstep chain in
one process, the recorder in another: ``--container hydraulic_plant,supervisor,controller``);
``scenario --composed`` runs every node so inside the launcher itself. EXECUTABLE is one of
:data:`pwa_bringup.launcher.PARTICIPANTS`. The exit code is the largest of the nodes'
(130 after SIGINT/SIGTERM with a node unfinished, 2 for a bad argument or parameter).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ['main', 'node_cli', 'participant_factory']


def participant_factory(executable: str) -> Any:
    """The participant class of an executable (:data:`~pwa_bringup.launcher.PARTICIPANTS`);
    ``KeyError`` naming the known ones."""
    from .launcher import PARTICIPANTS

    if executable not in PARTICIPANTS:
        raise KeyError(f'{executable!r} cannot run in a container (known: '
                       f'{", ".join(sorted(PARTICIPANTS))})')
    mod, cls = PARTICIPANTS[executable]
    return getattr(importlib.import_module(mod), cls)


def node_cli(name: str, params_file: Path | str, run_id: int,
             remaps: Sequence[tuple[str, str]] = ()) -> list[str]:
    """The ``cli_args`` of one node in a shared process: what its own process would get."""
    cli = ['--ros-args', '-r', f'__node:={name}', '--params-file', str(params_file),
           '-p', f'run_id:={int(run_id)}']
    for src, dst in remaps:
        cli += ['-r', f'{src}:={dst}']
    return cli


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='container', description=__doc__.split('\n\n')[1])
    ap.add_argument('nodes', nargs='+', metavar='NODE=EXECUTABLE')
    ap.add_argument('--params-file', required=True, type=Path)
    ap.add_argument('--run-id', required=True, type=int)
    ap.add_argument('--bag', default=None, help="the recorder's bag (its parameter bag)")
    ap.add_argument('--intra-process', default='on', choices=('on', 'off'))
    ap.add_argument('--remap', action='append', default=[], metavar='NODE:FROM:=TO')
    return ap


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``container``."""
    from pwa_runtime.node import main_wrapper

    argv = list(sys.argv if args is None else args)
    ap = _parser()
    a = ap.parse_args(argv[1:])
    specs: list[tuple[str, str]] = []
    for item in a.nodes:
        name, sep, exe = item.partition('=')
        if not sep or not name or not exe:
            ap.error(f'{item!r}: expected NODE=EXECUTABLE')
        if name in (n for n, _e in specs):
            ap.error(f'node {name!r} given twice')
        specs.append((name, exe))
    remaps: dict[str, list[tuple[str, str]]] = {}
    for item in a.remap:
        node, sep1, rule = item.partition(':')
        src, sep2, dst = rule.partition(':=')
        if not (sep1 and sep2 and src and dst) or node not in dict(specs):
            ap.error(f'--remap {item!r}: expected NODE:FROM:=TO with NODE one of '
                     f'{[n for n, _e in specs]}')
        remaps.setdefault(node, []).append((src, dst))
    try:
        factories = [(name, exe, participant_factory(exe)) for name, exe in specs]
    except KeyError as exc:
        ap.error(str(exc.args[0]))

    def build(ctx: Any, stop: Any) -> list[Any]:
        parts = []
        for name, exe, factory in factories:
            cli = node_cli(name, a.params_file, a.run_id, remaps.get(name, ()))
            if exe == 'recorder':
                parts.append(factory(ctx, cli, bag=a.bag, stop=stop))
            else:
                parts.append(factory(ctx, cli))
        return parts

    def spin_mode(parts: Sequence[Any]) -> str:
        modes = {p.p.get('spin', 'fast') for p in parts if isinstance(getattr(p, 'p', None),
                                                                      dict)}
        return 'executor' if 'executor' in modes else 'fast'

    try:
        return main_wrapper(build, argv[:1], spin_mode, intra_process=a.intra_process == 'on')
    finally:
        if any(exe == 'recorder' for _n, exe in specs):
            from .recorder import close_open_bags

            close_open_bags()


if __name__ == '__main__':
    sys.exit(main())
