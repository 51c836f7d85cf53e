"""Executable ``analyze``: completeness, plots of every field, step responses, and the (D.17)
indicators of a bag, from the bag alone.

``analyze BAG [--json FILE] [--plots DIR] [--reindex]``

Field names come from the bag itself (``layout.dim[0].label``), units from the nodes'
``run_info`` (``topics``: each topic's fields and units), else from this workspace's topic
specs, else none; so no package data is needed to read a bag of any stepper.

* **Complete** (:func:`bag_completion`, the one definition in
  :mod:`pwa_runtime.completion`): the stepper's own ``run_status`` (same run id) says DONE
  with the step count of the stepper's ``run_info`` ``steps``, and every expected lockstep
  topic holds every step of that run once. The step count is never the measurement count. A
  bag whose recorder never closed it (SIGKILL) is salvaged into a temporary copy and
  analysed; the bag itself is never modified (``--reindex`` rebuilds it in place, on
  request).
* **Plots** (``--plots DIR``): one figure per topic with every labelled field against ``t``;
  a step-response figure per controlled output (rise, settling, overshoot:
  :mod:`pwa_bringup.step_response`); for a mode-switching run (a ``supervisor`` in the bag's
  ``run_info``) the position / force / mode / valve figures.
* **Indicators** (mode-switching runs only): ``mode_switch.indicators.indicators`` -- the
  function the in-process runs call -- on the samples of every step, joined on ``k``.

JSON: ``complete``, ``reason``, ``completion`` (per-topic step counts), ``run_id``, ``steps``
(expected, from run_info), ``messages`` (per topic), ``salvaged``, ``switches``,
``indicators`` (``{"position": {"sse", "ise", "mse"}, "force": {...}}``, units m / m^2 s /
m^2 and N / N^2 s / N^2), ``details``, ``step_responses`` (per output), ``faults``. NaN is
written as ``null``. A bag that cannot be read: one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['analyze_bag', 'bag_completion', 'controlled_outputs', 'find_topic',
           'joined_series', 'load_bag', 'main', 'plot_bag', 'plot_run', 'run_info',
           'run_infos', 'topic_units']

MODE_NAME = {-1: 'position', 1: 'force'}
LOCKSTEP_NAMES = ('measurement', 'setpoint', 'command')
_HEADER = ('k', 't', 'run')


def find_topic(arrays: dict, name: str) -> str | None:
    """The bag topic whose last name component is ``name`` (namespaces allowed)."""
    hits = [t for t in arrays if t.rsplit('/', 1)[-1] == name]
    return hits[0] if hits else None


def run_infos(bag: str | Path) -> dict[str, dict[str, Any]]:
    """Node name -> its whole ``run_info`` (``parameters``, ``run_id``, ``topics``)."""
    from .bagio import iter_messages

    out: dict[str, dict] = {}
    for topic, msgtype, _t, msg in iter_messages(bag):
        if msgtype == 'std_msgs/msg/String' and topic.rsplit('/', 1)[-1] == 'run_info':
            try:
                d = json.loads(msg.data)
                if isinstance(d, dict) and isinstance(d.get('parameters'), dict):
                    out[str(d['node'])] = d
            except (ValueError, KeyError, TypeError, RecursionError):
                continue
    return out


def run_info(bag: str | Path) -> dict[str, dict]:
    """Node name -> parameters, from the bag's ``run_info`` messages."""
    return {n: d['parameters'] for n, d in run_infos(bag).items()}


def load_bag(bag: str | Path) -> dict[str, Any]:
    """Everything read from a bag in one pass: ``counts``, ``arrays``, ``infos``,
    ``custom`` (metadata custom_data), ``salvaged`` (it was never closed)."""
    from .bagio import BagError, bag_counts, bag_metadata, read_arrays, readable

    bag = Path(bag)
    with readable(bag) as (path, salvaged):
        custom = bag_metadata(path).get('custom_data') or {}
        if not isinstance(custom, dict):
            raise BagError(f'bag {bag}: metadata.yaml custom_data is not a mapping')
        d = {'counts': bag_counts(path), 'arrays': read_arrays(path),
             'infos': run_infos(path), 'custom': {str(k): str(v) for k, v in custom.items()},
             'salvaged': salvaged}
    if not any(a.fields for a in d['arrays'].values()):
        what = ('only unlabelled Float64MultiArray topics (no layout.dim[0].label)'
                if d['arrays'] else 'no Float64MultiArray topic')
        raise BagError(f'bag {bag}: {what}; nothing to analyse')
    return d


def _stepper(infos: dict[str, dict], run_id: int | None = None) -> dict | None:
    """The stepper's run_info: the node that announces ``steps`` (of ``run_id`` if given)."""
    cands = [d for d in infos.values() if 'steps' in d['parameters']]
    if run_id is not None:
        cands = [d for d in cands if d.get('run_id') == run_id] or cands
    return cands[0] if cands else None


def _rows(arr) -> list[dict[str, float]]:
    return [dict(zip(arr.fields, map(float, row))) for row in arr.data]


def _bag_run_id(d: dict[str, Any]) -> int | None:
    """The run the bag belongs to: the recorder's bound run id, else the stepper's
    run_info, else the run field of the first measurement."""
    from pwa_runtime.completion import valid_run_id

    rid = d['custom'].get('pwa.run_id')
    if valid_run_id(rid):
        return int(float(rid))
    st = _stepper(d['infos'])
    if st is not None and valid_run_id(st.get('run_id')):
        return int(st['run_id'])
    tm = find_topic(d['arrays'], 'measurement')
    if tm is not None and 'run' in d['arrays'][tm] and len(d['arrays'][tm]):
        r = d['arrays'][tm]['run'][0]
        if valid_run_id(r):
            return int(r)
    return None


def _of_run(arr, run_id: int | None) -> np.ndarray:
    """Row mask of ``arr``: rows of run ``run_id`` (all rows if the topic has no run)."""
    if run_id is None or 'run' not in arr:
        return np.ones(len(arr), bool)
    return arr['run'] == float(run_id)


def bag_completion(bag: str | Path | None = None, loaded: dict[str, Any] | None = None):
    """:func:`pwa_runtime.completion.completion` of a bag (read, or as :func:`load_bag`
    gave it). Expected topics: the recorder's ``pwa.expect`` (metadata custom_data), else
    every measurement/setpoint/command topic holding a message."""
    from pwa_runtime.completion import completion

    d = loaded if loaded is not None else load_bag(bag)
    arrays, counts = d['arrays'], d['counts']
    rid = _bag_run_id(d)
    st = _stepper(d['infos'], rid)
    n = st['parameters'].get('steps') if st is not None else None
    ts = find_topic(arrays, 'run_status')
    statuses = _rows(arrays[ts]) if ts is not None else []
    expect = [t for t in d['custom'].get('pwa.expect', '').split(',') if t]
    if not expect:
        expect = [t for t in counts if t.rsplit('/', 1)[-1] in LOCKSTEP_NAMES and counts[t]]
    ks = {}
    for t in expect:
        a = arrays.get(t)
        ks[t] = [] if a is None or 'k' not in a else a['k'][_of_run(a, rid)]
    return completion(rid, n, statuses, ks, expected_topics=expect)


def joined_series(arrays: dict, run_id: int | None = None) -> dict[str, np.ndarray]:
    """Measurement, setpoint and command rows of one run joined on ``k`` (steps present in
    all); {} if the bag has no measurement with ``k`` and ``t``."""
    tm = find_topic(arrays, 'measurement')
    if tm is None or 'k' not in arrays[tm] or 't' not in arrays[tm]:
        return {}
    meas = arrays[tm]
    mm = _of_run(meas, run_id)
    k_all = meas['k']
    ok = mm & np.isfinite(k_all) & (k_all >= 0)
    k = np.where(ok, k_all, -1).astype(np.int64)
    keep = ok.copy()
    others = {}
    for name in ('setpoint', 'command'):
        top = find_topic(arrays, name)
        if top is None or len(arrays[top]) == 0 or 'k' not in arrays[top]:
            continue
        arr = arrays[top]
        ka = arr['k']
        good = _of_run(arr, run_id) & np.isfinite(ka) & (ka >= 0)
        idx: dict[int, int] = {}
        for i in np.flatnonzero(good):
            idx.setdefault(int(ka[i]), int(i))
        keep &= np.array([int(kk) in idx for kk in k], dtype=bool)
        others[name] = (arr, idx)
    _, first = np.unique(k, return_index=True)   # a duplicate k keeps its first sample
    uniq = np.zeros(k.size, bool)
    uniq[first] = True
    keep &= uniq
    ks = k[keep]
    order = np.argsort(ks, kind='stable')
    ks = ks[order]
    rows = np.flatnonzero(keep)[order]
    series: dict[str, np.ndarray] = {'k': ks}
    for f in meas.fields:
        if f != 'k':
            series[f] = meas[f][rows]
    for name, (arr, idx) in others.items():
        sel = np.array([idx[int(kk)] for kk in ks], dtype=np.int64)
        for f in arr.fields:
            if f in _HEADER:
                continue
            series[f if f not in series else f'{name}.{f}'] = arr.data[sel, arr.fields.index(f)]
    return series


def _workspace_specs() -> list:
    """Every TopicSpec of this workspace's topic modules (the fallback for units)."""
    import importlib

    from pwa_runtime.topics import TopicSpec

    specs = []
    for mod in ('pwa_runtime.topics', 'pwa_plant.topics', 'diode_circuit.topics',
                'pwa_controller.topics', 'mode_switch.topics'):
        try:
            m = importlib.import_module(mod)
        except ImportError:
            continue
        specs += [v for v in vars(m).values() if isinstance(v, TopicSpec)]
    return specs


def topic_units(arrays: dict, infos: dict[str, dict]) -> dict[str, dict[str, str]]:
    """Bag topic -> field -> unit: from the nodes' run_info ``topics`` (the layout each node
    announced), else from this workspace's topic specs with the same name and fields, else
    '' (unknown)."""
    announced: dict[str, dict[str, str]] = {}
    for d in infos.values():
        tops = d.get('topics')
        if not isinstance(tops, dict):
            continue
        for name, lay in tops.items():
            try:
                announced[str(name).rsplit('/', 1)[-1]] = dict(zip(
                    map(str, lay['fields']), map(str, lay['units']), strict=True))
            except (KeyError, TypeError, ValueError):
                continue
    specs = None
    out: dict[str, dict[str, str]] = {}
    for topic, arr in arrays.items():
        base = topic.rsplit('/', 1)[-1]
        units = announced.get(base)
        if units is None or set(units) != set(arr.fields):
            if specs is None:
                specs = _workspace_specs()
            units = next((dict(zip(s.fields, s.units)) for s in specs
                          if s.name.rsplit('/', 1)[-1] == base and s.fields == arr.fields),
                         {})
        out[topic] = {f: units.get(f, '') for f in arr.fields}
    return out


def controlled_outputs(series: dict[str, np.ndarray], units: dict[str, dict[str, str]],
                       infos: dict[str, dict], arrays: dict) -> list[tuple[str, str | float]]:
    """``[(output field, reference field or constant), ...]`` of the run, from its run_info:
    a state-feedback controller's ``output_field`` and ``reference_field`` (or constant
    ``reference``); every setpoint ``ref_<q>`` with the one measurement field of its unit."""
    pairs: list[tuple[str, str | float]] = []
    ctl = next((d['parameters'] for d in infos.values()
                if d['parameters'].get('law') == 'state_feedback'), None)
    if ctl is not None and ctl.get('output_field') in series:
        src = ctl.get('reference_field', '')
        if src == 'setpoint' and 'ref' in series:
            pairs.append((ctl['output_field'], 'ref'))
        elif src and src in series:
            pairs.append((ctl['output_field'], src))
        elif not src:
            try:
                pairs.append((ctl['output_field'], float(ctl.get('reference', 0.0))))
            except (TypeError, ValueError):
                pass
    tm, tsp = find_topic(arrays, 'measurement'), find_topic(arrays, 'setpoint')
    if tm is not None and tsp is not None:
        mu, su = units.get(tm, {}), units.get(tsp, {})
        for f in arrays[tsp].fields:
            if not f.startswith('ref_') or f not in series or not su.get(f):
                continue
            same = [m for m in arrays[tm].fields if m not in _HEADER and mu.get(m) == su[f]]
            if len(same) == 1 and same[0] in series:
                pairs.append((same[0], f))
    return pairs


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


def analyze_bag(bag: str | Path, loaded: dict[str, Any] | None = None) -> dict[str, Any]:
    """Everything ``analyze`` reports, as a dict (see the module docstring).

    Raises
    ------
    FileNotFoundError, BagError
        No bag, or a bag that cannot be read (one line).
    """
    from mode_switch.indicators import indicators

    from .step_response import step_responses

    bag = Path(bag)
    d = loaded if loaded is not None else load_bag(bag)
    arrays, infos = d['arrays'], d['infos']
    comp = bag_completion(loaded=d)
    s = joined_series(arrays, comp.run_id)
    out: dict[str, Any] = {'bag': str(bag), 'messages': d['counts'], 'salvaged': d['salvaged'],
                           'complete': comp.complete, 'reason': comp.reason,
                           'completion': comp.as_dict(), 'run_id': comp.run_id,
                           'steps': comp.expected_steps,
                           'samples_joined': int(s['k'].size) if s else 0}
    faults: dict[str, Any] = {}
    ts = find_topic(arrays, 'run_status')
    if ts and len(arrays[ts]) and 'faults' in arrays[ts]:
        faults['rejected_by_stepper'] = float(arrays[ts]['faults'][-1])
    faults['state'] = comp.state
    if 'status' in s:
        st = s['status']
        faults['command_status'] = {str(v): int((st == v).sum())
                                    for v in np.unique(st[np.isfinite(st)])}
    faults['rows_left_out'] = {t: len(a.rejected) for t, a in arrays.items() if a.rejected}
    for key in ('pwa.rejected_other_run', 'pwa.unreadable', 'pwa.stop'):
        if key in d['custom']:
            faults[key] = d['custom'][key]
    out['faults'] = faults
    mode_switching = 'supervisor' in infos or ('mode' in s and not infos)
    if mode_switching and {'mode', 'ref', 'x', 'f_l'} <= set(s) and s['k'].size >= 2:
        mode = s['mode']
        ind = indicators(s['t'], mode, s['ref'], s['x'], s['f_l'])
        out['indicators'] = {MODE_NAME[h]: {q: ind[f'{q}_{MODE_NAME[h]}']
                                           for q in ('sse', 'ise', 'mse')} for h in (-1, 1)}
        out['details'] = ind
        sw = np.flatnonzero(np.diff(mode)) + 1
        out['switches'] = [{'t': float(s['t'][i]),
                            'to': MODE_NAME.get(int(mode[i]), str(mode[i]))} for i in sw]
    else:
        out['indicators'] = {}
        out['switches'] = []
    units = topic_units(arrays, infos)
    out['units'] = units
    out['step_responses'] = {}
    if s and s['k'].size >= 5:
        for y, r in controlled_outputs(s, units, infos, arrays):
            ref = s[r] if isinstance(r, str) else np.full(s['t'].size, r)
            out['step_responses'][y] = {'reference': r if isinstance(r, str) else float(r),
                                        'steps': [m.as_dict() for m in
                                                  step_responses(s['t'], ref, s[y])]}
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


def plot_run(s: dict[str, np.ndarray], infos: dict[str, dict], out_dir: str | Path
             ) -> list[str]:
    """Mode-switching run: position vs reference, force vs reference with thresholds, mode,
    valve command (PNG), from the joined series and the run_info."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    info = {n: d['parameters'] for n, d in infos.items()}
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


def _safe_name(topic: str) -> str:
    return ''.join(c if c.isalnum() or c in '-_' else '_' for c in topic.strip('/')) or 'topic'


def plot_bag(bag: str | Path, out_dir: str | Path, loaded: dict[str, Any] | None = None,
             result: dict[str, Any] | None = None) -> list[str]:
    """Every labelled field of every topic against ``t`` (one PNG per topic, units in the
    axis labels), a step-response PNG per controlled output, and for a mode-switching run
    the hydraulic figures of :func:`plot_run`. Returns the file names written."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    d = loaded if loaded is not None else load_bag(bag)
    res = result if result is not None else analyze_bag(bag, d)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    units = res['units']
    files: list[str] = []
    for topic, arr in sorted(d['arrays'].items()):
        fields = [f for f in arr.fields if f not in _HEADER]
        if not fields or len(arr) == 0:
            continue
        x = arr['t'] if 't' in arr else arr.stamps_ns * 1e-9
        step = max(1, len(arr) // 20000)       # at most ~20000 points per line
        fig, axes = plt.subplots(len(fields), 1, sharex=True, squeeze=False,
                                 figsize=(8, 1.6 + 1.4 * len(fields)))
        for ax, f in zip(axes[:, 0], fields):
            u = units.get(topic, {}).get(f, '')
            ax.plot(x[::step], arr[f][::step], lw=0.7)
            ax.set_ylabel(f'{f} [{u}]' if u else f, fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1, 0].set_xlabel('t [s]')
        axes[0, 0].set_title(f'{topic} ({len(arr)} messages)')
        fig.tight_layout()
        name = f'topic_{_safe_name(topic)}.png'
        fig.savefig(out_dir / name, dpi=100)
        plt.close(fig)
        files.append(name)
    comp_run = res.get('run_id')
    s = joined_series(d['arrays'], comp_run)
    tm = find_topic(d['arrays'], 'measurement')
    for y, sr in res['step_responses'].items():
        r = sr['reference']
        ref = s[r] if isinstance(r, str) else np.full(s['t'].size, r)
        u = units.get(tm, {}).get(y, '') if tm else ''
        fig, ax = plt.subplots(figsize=(8, 3.6))
        ax.plot(s['t'], s[y], lw=0.8, label=f'{y} (measured)')
        ax.plot(s['t'], ref, '--', lw=0.8, label=f'reference ({r})')
        for m in sr['steps']:
            if math.isfinite(m['rise_time']):
                ax.axvline(m['t_step'], color='k', lw=0.5, ls=':')
                ax.annotate(f"rise {m['rise_time']:.3g} s\nsettle {m['settling_time']:.3g} s"
                            f"\novershoot {m['overshoot_pct']:.3g} %",
                            (m['t_step'], m['y_final']), fontsize=7)
        ax.set(xlabel='t [s]', ylabel=f'{y} [{u}]' if u else y,
               title=f'Step response of {y}')
        ax.legend(loc='best', fontsize=8)
        fig.tight_layout()
        name = f'step_{_safe_name(y)}.png'
        fig.savefig(out_dir / name, dpi=100)
        plt.close(fig)
        files.append(name)
    if res['indicators'] and {'x', 'f_l'} <= set(s):
        files += plot_run(s, d['infos'], out_dir)
    return files


def _print(res: dict) -> None:
    print(f'bag {res["bag"]}: {res["steps"]} steps expected, complete: {res["complete"]} '
          f'({res["reason"]})' + (' [salvaged: the bag was never closed]'
                                  if res['salvaged'] else ''))
    for topic, n in sorted(res['messages'].items()):
        print(f'  {topic}: {n} messages')
    for sw in res['switches']:
        print(f'  switch to {sw["to"]} at t = {sw["t"]:.4f} s')
    units = {'position': ('m', 'm^2 s', 'm^2'), 'force': ('N', 'N^2 s', 'N^2')}
    for mode, vals in res['indicators'].items():
        u = units[mode]
        print(f'  {mode}: SSE {vals["sse"]:.6g} {u[0]}, ISE {vals["ise"]:.6g} {u[1]}, '
              f'MSE {vals["mse"]:.6g} {u[2]}')
    for y, sr in res['step_responses'].items():
        for m in sr['steps']:
            if math.isfinite(m['rise_time']):
                print(f'  step of {y} at t = {m["t_step"]:.4g} s: rise {m["rise_time"]:.4g} s, '
                      f'settling {m["settling_time"]:.4g} s, overshoot '
                      f'{m["overshoot_pct"]:.3g} %')
    if res['faults']:
        print(f'  faults: {res["faults"]}')


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``analyze``."""
    from .bagio import BagError, needs_reindex, reindex

    ap = argparse.ArgumentParser(prog='analyze', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', type=Path)
    ap.add_argument('--json', type=Path, default=None, help='write the results here')
    ap.add_argument('--plots', type=Path, default=None, help='write PNG plots here')
    ap.add_argument('--reindex', action='store_true',
                    help='rebuild a never-closed bag in place first (the old storage file is '
                         'kept in BAG.run/); without it the bag is never modified')
    a = ap.parse_args(argv)
    try:
        if a.reindex and needs_reindex(a.bag):
            reindex(a.bag, in_place=True)
        d = load_bag(a.bag)
        res = analyze_bag(a.bag, d)
        _print(res)
        if a.json is not None:
            a.json.parent.mkdir(parents=True, exist_ok=True)
            a.json.write_text(json.dumps(_nan_to_none(res), indent=2, sort_keys=True,
                                         allow_nan=False))
        if a.plots is not None:
            files = plot_bag(a.bag, a.plots, d, res)
            print(f'  plots: {", ".join(str(a.plots / f) for f in files)}')
    except (FileNotFoundError, BagError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
