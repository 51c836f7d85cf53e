"""``reproduce``: regenerate the thesis' figures and tables with the project's own code.

    reproduce --list
    reproduce NAME [NAME ...] --out DIR [--quick]
    reproduce all --out DIR [--quick]

Each entry writes ``DIR/NAME.json`` (``source``, ``ours``, ``thesis``, ``notes``, ``plots``) and
its PNG plots; ``all`` also writes ``DIR/index.md`` with our numbers beside the thesis' printed
ones. The entries come from every package's ``reproduce_entries.ENTRIES``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
import traceback
from pathlib import Path
from typing import Any

from pwa_plant.reproduce_api import Entry, StudyResult, check_flat

__all__ = ['ENTRY_MODULES', 'collect_entries', 'run_entry', 'write_index', 'main']

#: Packages whose ``reproduce_entries`` module contributes entries, in listing order.
ENTRY_MODULES = (
    'pwa_plant.reproduce_entries',
    'pwa_controller.reproduce_entries',
    'mode_switch.reproduce_entries',
    'diode_circuit.reproduce_entries',
    'pwa_bringup.reproduce_entries',
)


def collect_entries() -> dict[str, Entry]:
    """All registered entries by name; a name registered twice is an error."""
    entries: dict[str, Entry] = {}
    for mod_name in ENTRY_MODULES:
        module = importlib.import_module(mod_name)
        for entry in module.ENTRIES:
            if entry.name in entries:
                raise RuntimeError(f'reproduce entry {entry.name!r} is registered twice '
                                   f'(again in {mod_name})')
            entries[entry.name] = entry
    return entries


def _jsonable(value: Any) -> Any:
    if hasattr(value, 'tolist'):
        return value.tolist()
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, 'item'):
        return value.item()
    return value


def run_entry(entry: Entry, out_dir: Path, quick: bool = False) -> dict[str, Any]:
    """Run one entry, write ``out_dir/NAME.json`` and return what was written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = entry.run(out_dir, quick)
    if not isinstance(result, StudyResult):
        raise TypeError(f'{entry.name}: run() must return a StudyResult, '
                        f'got {type(result).__name__}')
    ours = _jsonable(result.ours)
    check_flat(entry.name, ours)
    missing = [p for p in result.plots if not (out_dir / p).is_file()]
    if missing:
        raise RuntimeError(f'{entry.name}: plots named but not written: {missing}')
    record = {
        'name': entry.name,
        'source': entry.source,
        'description': entry.description,
        'ours': ours,
        'thesis': _jsonable(result.thesis),
        'expected': _jsonable(result.expected),
        'expected_derivation': dict(result.expected_derivation),
        'circular': entry.circular,
        'notes': result.notes,
        'plots': list(result.plots),
        'quick': quick,
        'seconds': round(time.perf_counter() - t0, 3),
    }
    (out_dir / f'{entry.name}.json').write_text(json.dumps(record, indent=2) + '\n')
    return record


def _fmt(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, list):
        inner = ', '.join(_fmt(v) for v in value[:8])
        return f'[{inner}{", …" if len(value) > 8 else ""}]'
    return str(value)


def write_index(records: list[dict[str, Any]], failures: dict[str, str], out_dir: Path) -> Path:
    """Write ``index.md``: one table per entry, our number beside the printed one."""
    lines = ['# Reproduced figures and tables', '',
             'Our numbers beside the thesis\' printed ones (blank where the thesis prints none).',
             '']
    for rec in records:
        lines += [f'## {rec["name"]} — {rec["source"]}', '']
        if rec.get('description'):
            lines += [rec['description'], '']
        if rec.get('circular'):
            lines += [f'**Inputs are the compared numbers:** {rec["circular"]}', '']
        exp = rec.get('expected', {})
        lines += ['| quantity | ours | thesis (printed) | expected (derived) |',
                  '| --- | --- | --- | --- |']
        for key, value in rec['ours'].items():
            lines.append(f'| {key} | {_fmt(value)} | {_fmt(rec["thesis"].get(key))} | '
                         f'{_fmt(exp.get(key))} |')
        for key in [k for k in rec['thesis'] if k not in rec['ours']]:
            lines.append(f'| {key} |  | {_fmt(rec["thesis"][key])} | {_fmt(exp.get(key))} |')
        for key in [k for k in exp if k not in rec['ours'] and k not in rec['thesis']]:
            lines.append(f'| {key} |  |  | {_fmt(exp[key])} |')
        lines.append('')
        for key, how in rec.get('expected_derivation', {}).items():
            lines.append(f'- expected {key}: {how}')
        if rec.get('expected_derivation'):
            lines.append('')
        if rec['notes']:
            lines += [rec['notes'], '']
        for plot in rec['plots']:
            lines.append(f'![{plot}]({plot})')
        lines += [f'({rec["seconds"]} s{", quick" if rec["quick"] else ""})', '']
    if failures:
        lines += ['## Failed entries', '']
        for name, err in failures.items():
            lines.append(f'- **{name}**: {err}')
        lines.append('')
    path = out_dir / 'index.md'
    path.write_text('\n'.join(lines))
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='reproduce', description=__doc__.split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('names', nargs='*', help="entry names, or 'all'")
    parser.add_argument('--out', type=Path, default=Path('out/reproduce'),
                        help='output directory (default out/reproduce)')
    parser.add_argument('--list', action='store_true', help='list the entries and exit')
    parser.add_argument('--quick', action='store_true',
                        help='shorter horizons and fewer repetitions (what the tests run)')
    args = parser.parse_args(argv)
    entries = collect_entries()
    if args.list or not args.names:
        width = max((len(n) for n in entries), default=4)
        for name, entry in entries.items():
            mark = '  [circular: ' + entry.circular + ']' if entry.circular else ''
            print(f'{name:<{width}}  {entry.source:<22}  {entry.description}{mark}')
        if not args.list and not args.names:
            parser.print_usage()
            return 2
        return 0
    names = list(entries) if args.names == ['all'] else args.names
    unknown = [n for n in names if n not in entries]
    if unknown:
        print(f'reproduce: unknown entries {unknown}; known: {", ".join(entries)}',
              file=sys.stderr)
        return 2
    records, failures = [], {}
    for i, name in enumerate(names, 1):
        print(f'[{i}/{len(names)}] {name} ({entries[name].source}) ...', flush=True)
        try:
            rec = run_entry(entries[name], args.out, quick=args.quick)
        except Exception as exc:  # one broken study must not lose the others' results
            failures[name] = f'{type(exc).__name__}: {exc}'
            traceback.print_exc()
            print(f'    FAILED: {failures[name]}', flush=True)
            continue
        records.append(rec)
        shown = ', '.join(f'{k}={_fmt(v)}' for k, v in list(rec['ours'].items())[:6])
        print(f'    {rec["seconds"]} s: {shown}', flush=True)
    if args.names == ['all']:
        print(f'index: {write_index(records, failures, args.out)}')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
