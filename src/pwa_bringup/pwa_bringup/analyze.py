"""Executable ``analyze``: the (D.17) indicators, switch times and plots of a bag, from the bag.

``analyze BAG [--json FILE] [--plots DIR]``

Field names come from the bag itself (``layout.dim[0].label``), the switching thresholds
from the supervisor's ``run_info`` message, so no package data is needed to read a bag. The
indicators are computed by ``mode_switch.indicators.indicators`` -- the same function the
in-process runs call -- on the samples of every step: time and measurement from
``measurement``, mode and active reference from ``setpoint`` (joined on the step index k).

JSON: ``steps``, ``messages`` (per topic), ``switches`` (list of ``{"t": s, "to":
"force"|"position"}``), ``indicators`` (``{"position": {"sse", "ise", "mse"}, "force":
{...}}``, units m / m^2 s / m^2 and N / N^2 s / N^2), ``details`` (every figure
``indicators`` returns), ``faults`` (rejected messages, command status counts), ``complete``.
NaN is written as ``null``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['analyze_bag', 'find_topic', 'joined_series', 'main', 'plot_run', 'run_info']

MODE_NAME = {-1: 'position', 1: 'force'}


def find_topic(arrays: dict, name: str) -> str | None:
    """The bag topic whose last name component is ``name`` (namespaces allowed)."""
    hits = [t for t in arrays if t.rsplit('/', 1)[-1] == name]
    return hits[0] if hits else None


def run_info(bag: str | Path) -> dict[str, dict]:
    """Node name -> parameters, from the bag's ``run_info`` messages."""
    from .bagio import iter_messages

    out: dict[str, dict] = {}
    for topic, msgtype, _t, msg in iter_messages(bag):
        if msgtype == 'std_msgs/msg/String' and topic.rsplit('/', 1)[-1] == 'run_info':
            try:
                d = json.loads(msg.data)
                out[d['node']] = d['parameters']
            except (ValueError, KeyError, TypeError):
                continue
    return out


def joined_series(arrays: dict) -> dict[str, np.ndarray]:
    """Measurement, setpoint and command rows joined on ``k`` (steps present in all)."""
    tm = find_topic(arrays, 'measurement')
    if tm is None:
        raise ValueError('bag has no measurement topic')
    meas = arrays[tm]
    series: dict[str, np.ndarray] = {}
    k = meas['k'].astype(np.int64)
    keep = np.ones(k.size, bool)
    others = {}
    for name in ('setpoint', 'command'):
        top = find_topic(arrays, name)
        if top is None or len(arrays[top]) == 0:
            continue
        arr = arrays[top]
        ka = arr['k'].astype(np.int64)
        ok = ka >= 0
        idx = {int(kk): i for i, kk in enumerate(ka) if ok[i]}
        keep &= np.array([int(kk) in idx for kk in k])
        others[name] = (arr, idx)
    _, first = np.unique(k, return_index=True)   # a duplicate k keeps its first sample
    uniq = np.zeros(k.size, bool)
    uniq[first] = True
    keep &= uniq
    ks = k[keep]
    order = np.argsort(ks, kind='stable')
    ks = ks[order]
    rows = np.flatnonzero(keep)[order]
    series['k'] = ks
    for f in meas.fields:
        series[f] = meas[f][rows]
    for name, (arr, idx) in others.items():
        sel = np.array([idx[int(kk)] for kk in ks], dtype=np.int64)
        for f in arr.fields:
            if f in ('k', 't'):
                continue
            series[f if f not in series else f'{name}.{f}'] = arr.data[sel, arr.fields.index(f)]
    return series


def _nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_nan_to_none(v) for v in obj]
    if isinstance(obj, np.generic):
        return _nan_to_none(obj.item())
    return obj


def analyze_bag(bag: str | Path) -> dict[str, Any]:
    """Everything ``analyze`` reports, as a dict (see the module docstring)."""
    from mode_switch.indicators import indicators

    from .bagio import bag_counts, read_arrays

    bag = Path(bag)
    counts = bag_counts(bag)
    arrays = read_arrays(bag)
    s = joined_series(arrays)
    out: dict[str, Any] = {'bag': str(bag), 'messages': counts}
    ts = find_topic(arrays, 'run_status')
    steps = int(arrays[ts]['steps'][-1]) if ts and len(arrays[ts]) else int(s['k'].size)
    out['steps'] = steps
    out['samples_joined'] = int(s['k'].size)
    expected = [t for t in counts if t.rsplit('/', 1)[-1] in ('measurement', 'setpoint',
                                                              'command') and counts[t]]
    out['complete'] = all(counts[t] >= steps for t in expected) and s['k'].size == steps
    faults: dict[str, Any] = {}
    if ts and len(arrays[ts]):
        faults['rejected_by_stepper'] = int(arrays[ts]['faults'][-1])
        faults['state'] = ['RUNNING', 'DONE', 'ABORTED'][int(arrays[ts]['state'][-1])]
    if 'status' in s:
        st = s['status'].astype(int)
        faults['command_status'] = {str(v): int((st == v).sum()) for v in np.unique(st)}
    faults['rows_left_out'] = {t: len(a.rejected) for t, a in arrays.items() if a.rejected}
    out['faults'] = faults
    if 'mode' in s and s['k'].size >= 2:
        mode = s['mode']
        ind = indicators(s['t'], mode, s['ref'], s['x'], s['f_l'])
        out['indicators'] = {MODE_NAME[h]: {q: ind[f'{q}_{MODE_NAME[h]}']
                                           for q in ('sse', 'ise', 'mse')} for h in (-1, 1)}
        out['details'] = ind
        sw = np.flatnonzero(np.diff(mode)) + 1
        out['switches'] = [{'t': float(s['t'][i]), 'to': MODE_NAME[int(mode[i])]} for i in sw]
    else:
        out['indicators'] = {}
        out['switches'] = []
    return out


def _thresholds(info: dict) -> list[tuple[float, str]]:
    """Switching thresholds on F_L [N] from the supervisor's recorded relay."""
    relay = info.get('supervisor', {}).get('relay_spec')
    if not relay:
        return []
    off = float(relay.get('offset', 0.0))
    if relay.get('kind') == 'hysteresis':
        return [(off + float(relay['alpha']), 'to force (xi + alpha)'),
                (off + float(relay['beta']), 'to position (xi + beta)')]
    return [(off + float(relay.get('threshold', 0.0)), 'switching threshold (xi + level)')]


def plot_run(bag: str | Path, out_dir: str | Path) -> list[str]:
    """Position vs reference, force vs reference with thresholds, mode, valve command (PNG)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .bagio import read_arrays

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    s = joined_series(read_arrays(bag))
    info = run_info(bag)
    t = s['t']
    files = []

    def save(fig, name):
        fig.tight_layout()
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        files.append(name)

    force_mode = s['mode'] > 0 if 'mode' in s else np.zeros(t.size, bool)

    def shade(ax):
        if force_mode.any():
            ax.fill_between(t, 0, 1, where=force_mode, transform=ax.get_xaxis_transform(),
                            color='tab:orange', alpha=0.12, label='force mode')

    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(t, 1e3 * s['x'], label='x (measured)')
    if 'ref_x' in s:
        ax.plot(t, 1e3 * s['ref_x'], '--', label='position reference')
    shade(ax)
    ax.set(xlabel='t [s]', ylabel='position [mm]', title='Position vs reference')
    ax.legend(loc='best', fontsize=8)
    save(fig, 'position.png')

    fig, ax = plt.subplots(figsize=(8, 3.6))
    ax.plot(t, 1e-3 * s['f_l'], lw=0.6, label='F_L (measured)')
    if 'ref_f' in s:
        ax.plot(t, 1e-3 * s['ref_f'], '--', label='force reference')
    for level, label in _thresholds(info):
        ax.axhline(1e-3 * level, color='k', lw=0.8, ls=':', label=label)
    shade(ax)
    ax.set(xlabel='t [s]', ylabel='force [kN]', title='Force vs reference, switching thresholds')
    ax.legend(loc='best', fontsize=8)
    save(fig, 'force.png')

    if 'mode' in s:
        fig, ax = plt.subplots(figsize=(8, 2.4))
        ax.step(t, s['mode'], where='post')
        ax.set(xlabel='t [s]', ylabel='mode h', yticks=[-1, 1],
               yticklabels=['-1 position', '+1 force'], title='Control mode')
        save(fig, 'mode.png')

    if 'u' in s:
        fig, ax = plt.subplots(figsize=(8, 3.2))
        ax.plot(t, 100 * s['u'], lw=0.7, label='u (valve command)')
        if 'u_c' in s:
            ax.plot(t, 100 * s['u_c'], lw=0.5, alpha=0.6, label='u_c (law, before compensator)')
        if 'spool' in s:
            ax.plot(t, 100 * s['spool'], lw=0.5, alpha=0.6, label='spool (measured)')
        shade(ax)
        ax.set(xlabel='t [s]', ylabel='opening [%]', title='Valve command')
        ax.legend(loc='best', fontsize=8)
        save(fig, 'valve.png')
    return files


def _print(res: dict) -> None:
    print(f'bag {res["bag"]}: {res["steps"]} steps, complete: {res["complete"]}')
    for topic, n in sorted(res['messages'].items()):
        print(f'  {topic}: {n} messages')
    for sw in res['switches']:
        print(f'  switch to {sw["to"]} at t = {sw["t"]:.4f} s')
    units = {'position': ('m', 'm^2 s', 'm^2'), 'force': ('N', 'N^2 s', 'N^2')}
    for mode, vals in res['indicators'].items():
        u = units[mode]
        print(f'  {mode}: SSE {vals["sse"]:.6g} {u[0]}, ISE {vals["ise"]:.6g} {u[1]}, '
              f'MSE {vals["mse"]:.6g} {u[2]}')
    if res['faults']:
        print(f'  faults: {res["faults"]}')


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``analyze``."""
    ap = argparse.ArgumentParser(prog='analyze', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', type=Path)
    ap.add_argument('--json', type=Path, default=None, help='write the results here')
    ap.add_argument('--plots', type=Path, default=None, help='write PNG plots here')
    a = ap.parse_args(argv)
    try:
        res = analyze_bag(a.bag)
    except (FileNotFoundError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    _print(res)
    if a.json is not None:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(_nan_to_none(res), indent=2, sort_keys=True,
                                     allow_nan=False))
    if a.plots is not None:
        files = plot_run(a.bag, a.plots)
        print(f'  plots: {", ".join(str(a.plots / f) for f in files)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
