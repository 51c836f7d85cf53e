"""The ``pwa`` command: work with PWA model files from the shell.

Verbs::

    pwa cut NONLINEAR.py -o MODEL.yaml [--max-error NAME=VALUE ...]
    pwa info MODEL.yaml [--u NAME=VALUE ...]
    pwa check MODEL.yaml [--samples N] [--max-jump J]
    pwa simulate MODEL.yaml --x0 NAME=VALUE ... [--u NAME=VALUE ...] --t-end T [--dt DT]
                 [--plot P.png] [--csv F.csv] [--npz F.npz] [--compare NONLINEAR.py]
    pwa verify MODEL.yaml [--u NAME=VALUE ...] [--box NAME=LO,HI ...]

``cut`` turns a Python nonlinear model (:mod:`.cutting`) into a model file (:mod:`.modelfile`)
and reports the achieved error and cell count; ``check`` runs the partition and continuity
checks; ``simulate`` runs :func:`~.simulate.simulate_pwa` under a constant input (the outcome
is printed, and the exit status is 2 when it is not ``'ok'``, e.g. ``'left_domain'``);
``verify`` searches a piecewise-quadratic Lyapunov function (1.27)-(1.29) at the equilibrium
for a constant input, with the shift to the equilibrium done here.

Import graph: this module is in ``pwa_plant`` (the bottom package) and imports only the PWA
core at module level; ``verify`` imports ``pwa_controller.design.lmi`` (the LMI code, which
needs cvxpy) when it runs and says so if that package is not installed.
Exit status: 0 success, 1 a check or certificate failed, 2 bad input or a run that did not
end 'ok'.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .modelfile import PWAModel, load_model, save_model
from .system import PWASystem, equilibria, shift_to_equilibrium

__all__ = ['main', 'build_parser', 'restrict']


class _Fail(Exception):
    pass


def _assign(model: PWAModel, items, which: str, default: float | None = None) -> np.ndarray:
    """``NAME=VALUE`` items (or plain numbers in order) for the states or the inputs."""
    vars_ = model.states if which == 'states' else model.inputs
    names = [v.name for v in vars_]
    out = {} if default is None else dict.fromkeys(names, default)
    plain = []
    for it in items or []:
        if '=' in it:
            k, v = it.split('=', 1)
            if k not in names:
                raise _Fail(f'{k!r} is not one of the {which} {names}')
            out[k] = _float(v, k)
        else:
            plain.append(_float(it, which))
    if plain:
        if len(plain) != len(names):
            raise _Fail(f'give {len(names)} values for the {which} {names}, got {len(plain)}')
        out.update(zip(names, plain))
    missing = [n for n in names if n not in out]
    if missing:
        raise _Fail(f'no value for the {which} {missing} (NAME=VALUE)')
    return np.array([out[n] for n in names], dtype=float)


def _float(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise _Fail(f'{what}: {text!r} is not a number') from None
    if not np.isfinite(v):
        raise _Fail(f'{what}: {text!r} is not finite')
    return v


def _load(path) -> PWAModel:
    try:
        return load_model(path)
    except ValueError as exc:
        raise _Fail(str(exc)) from None


# ------------------------------------------------------------------ verbs
def cmd_cut(args) -> int:
    from .cutting import cut, load_nonlinear

    bounds = {}
    for it in args.max_error or []:
        if '=' not in it:
            raise _Fail(f'--max-error {it!r}: use NAME=VALUE')
        k, v = it.split('=', 1)
        bounds[k] = _float(v, f'--max-error {k}')
    try:
        model = load_nonlinear(args.model)
        pm, rep = cut(model, bounds)
    except ValueError as exc:
        raise _Fail(str(exc)) from None
    out = save_model(pm, args.output)
    print('\n'.join(rep.lines()))
    print(f'wrote {out}')
    return 0


def cmd_info(args) -> int:
    m = _load(args.model)
    s = m.system
    print(f'model {m.name!r}: {m.description}' if m.description else f'model {m.name!r}')
    dom = s.domain
    for kind, vars_, off in (('state', m.states, 0), ('input', m.inputs, s.n_x)):
        for i, v in enumerate(vars_):
            lo, hi = dom[off + i]
            print(f'  {kind:6s} {v.name:12s} [{v.unit}]  domain [{lo:.6g}, {hi:.6g}]')
    for v in m.outputs:
        print(f'  output {v.name:12s} [{v.unit}]')
    print(f'cells: {len(s.cells)}' + (' (grid: ' + ' x '.join(
        f'{len(b) + 1} along {m.variables[i].name}' for i, b in s.grid) + ')'
        if s.grid is not None else ''))
    for c in m.characteristics:
        print(f'  characteristic {c.name!r} of {c.of}: {c.pwa.n_cells} cells; {c.source}')
    for k, v in m.sources.items():
        print(f'  source {k}: {v}')
    u = _assign(m, args.u, 'inputs', default=0.0)
    eqs = equilibria(s, u)
    txt = ', '.join(f'{v.name} = {val:.6g}' for v, val in zip(m.inputs, u))
    print(f'equilibria at {txt or "no input"}: {len(eqs)}')
    for e in eqs:
        xs = ', '.join(f'{v.name} = {val:.6g}' for v, val in zip(m.states, e.x))
        print(f'  {xs} in cell {e.cell!r}: {"stable" if e.stable else "not stable"} '
              f'(eigenvalues {", ".join(f"{complex(ev):.4g}" for ev in e.eigenvalues)})')
    return 0


def cmd_check(args) -> int:
    m = _load(args.model)
    s = m.system
    part = s.check_partition(n_samples=args.samples)
    print(f'partition: {"ok" if part.ok else "FAILED"}: {part.describe()} '
          f'({len(s.cells)} cells, {part.n_samples} samples)')
    cont = s.continuity()
    where = ''
    if cont.cells is not None:
        pt = ', '.join(f'{v.name} = {z:.6g}' for v, z in zip(m.variables, cont.where))
        where = (f' between cells {cont.cells[0]!r} and {cont.cells[1]!r} in '
                 f'd{m.states[cont.component].name}/dt at {pt}')
    print(f'continuity: largest jump of the vector field {cont.max_jump:.3g}{where}')
    ok = part.ok
    if args.max_jump is not None and cont.max_jump > args.max_jump:
        print(f'continuity: FAILED: jump {cont.max_jump:.3g} > --max-jump {args.max_jump:g}')
        ok = False
    return 0 if ok else 1


def cmd_simulate(args) -> int:
    from .simulate import simulate_pwa

    m = _load(args.model)
    s = m.system
    x0 = _assign(m, args.x0, 'states')
    u = _assign(m, args.u, 'inputs', default=0.0) if s.n_u else None
    try:
        r = simulate_pwa(s, x0, u, dt=args.dt, t_end=args.t_end)
    except ValueError as exc:
        raise _Fail(str(exc)) from None
    print(f'outcome: {r.outcome}' + (f': {r.message}' if r.message else ''))
    fin = ', '.join(f'{v.name} = {val:.6g} {v.unit}'.rstrip() for v, val in
                    zip(m.states, r.x[-1]))
    print(f'simulated {r.t[-1]:.6g} s in {len(r.t) - 1} samples, {len(r.switches)} switches; '
          f'final {fin}')
    ref = None
    if args.compare:
        from scipy.integrate import solve_ivp

        from .cutting import load_nonlinear
        try:
            nl = load_nonlinear(args.compare)
        except ValueError as exc:
            raise _Fail(str(exc)) from None
        uu = np.zeros(0) if u is None else u
        sol = solve_ivp(lambda t, x: nl.rhs(t, x, uu), (0.0, r.t[-1]), x0, t_eval=r.t,
                        rtol=1e-9, atol=1e-11)
        ref = sol.y.T
        err = np.max(np.abs(ref - r.x), axis=0)
        print('largest difference to the nonlinear model (solve_ivp): ' +
              ', '.join(f'{v.name} {e:.3g} {v.unit}'.rstrip() for v, e in zip(m.states, err)))
    names = [v.name for v in m.states]
    if args.csv:
        U = np.vstack([r.u, r.u[-1:]]) if len(r.u) else np.zeros((len(r.t), s.n_u))
        header = ','.join(['t'] + names + [v.name for v in m.inputs] + ['cell'])
        rows = np.column_stack([r.t, r.x, U[:len(r.t)], r.cell])
        np.savetxt(args.csv, rows, delimiter=',', header=header, comments='',
                   fmt=['%.17g'] * (rows.shape[1] - 1) + ['%d'])
        print(f'wrote {args.csv}')
    if args.npz:
        np.savez(args.npz, t=r.t, x=r.x, u=r.u, cell=r.cell, states=np.array(names),
                 cell_names=np.array(s.names), outcome=r.outcome)
        print(f'wrote {args.npz}')
    if args.plot:
        _plot(m, r, ref, args.plot)
        print(f'wrote {args.plot}')
    return 0 if r.outcome == 'ok' else 2


def _plot(m: PWAModel, r, ref, path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = len(m.states)
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n), sharex=True, squeeze=False)
    for i, (ax, v) in enumerate(zip(axes[:, 0], m.states)):
        ax.plot(r.t, r.x[:, i], label='PWA model')
        if ref is not None:
            ax.plot(r.t, ref[:, i], '--', label='nonlinear (solve_ivp)')
        ax.set_ylabel(f'{v.name} [{v.unit}]' if v.unit else v.name)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc='best', fontsize=8)
    axes[0, 0].set_title(f'{m.name}: outcome {r.outcome}')
    axes[-1, 0].set_xlabel('t [s]')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def restrict(system: PWASystem, box) -> PWASystem:
    """The cells of ``system`` that meet the state box ``box`` (interior), with ``box`` as
    the domain (an autonomous system). Cells that are not boxes are all kept."""
    box = np.asarray(box, float)
    bx = system.boxes()
    if bx is None:
        keep = list(system.cells)
    else:
        lo = np.maximum(bx[0][:, :system.n_x], box[:, 0])
        hi = np.minimum(bx[1][:, :system.n_x], box[:, 1])
        keep = [c for c, a, b in zip(system.cells, lo, hi) if np.all(b - a > 1e-12)]
    out = PWASystem(keep, system.n_x, system.n_u, domain=box)
    if bx is not None and len(keep) == len(system.cells):
        out.grid = system.grid
    return out


def cmd_verify(args) -> int:
    try:
        from pwa_controller.design.lmi import pwq_lyapunov
    except ImportError as exc:
        raise _Fail(f'pwa verify needs pwa_controller.design.lmi (package pwa_controller and '
                    f'cvxpy): {exc}') from None
    m = _load(args.model)
    s = m.system
    u = _assign(m, args.u, 'inputs', default=0.0)
    eqs = equilibria(s, u)
    if not eqs:
        raise _Fail('no equilibrium lies in its own cell at this input')
    if args.x_eq:
        xe = _assign(m, args.x_eq, 'states')
        eqs = sorted(eqs, key=lambda e: float(np.linalg.norm(np.asarray(e.x) - xe)))
    else:
        # default: a locally stable one, nearest the centre of the domain
        mid = s.domain[:s.n_x].mean(axis=1)
        eqs = sorted(eqs, key=lambda e: (not e.stable,
                                         float(np.linalg.norm(np.asarray(e.x) - mid))))
    eq = eqs[0]
    if len(eqs) > 1 and not args.x_eq:
        others = '; '.join(str(tuple(round(v, 6) for v in e.x)) for e in eqs[1:])
        print(f'note: {len(eqs)} equilibria, using a stable one nearest the centre of the '
              f'domain (others: {others}); choose with --x-eq')
    xs = np.asarray(eq.x)
    box = s.domain[:s.n_x].copy()
    names = [v.name for v in m.states]
    for it in args.box or []:
        if '=' not in it or ',' not in it:
            raise _Fail(f'--box {it!r}: use NAME=LO,HI')
        k, v = it.split('=', 1)
        if k not in names:
            raise _Fail(f'--box: {k!r} is not one of the states {names}')
        lo, hi = (_float(t, f'--box {k}') for t in v.split(',', 1))
        box[names.index(k)] = (lo, hi)
    if not np.all((box[:, 0] < xs) & (xs < box[:, 1])):
        raise _Fail(f'the equilibrium {xs.tolist()} lies outside the box {box.tolist()}')
    txt = ', '.join(f'{n} = {v:.6g}' for n, v in zip(names, xs))
    print(f'equilibrium {txt} in cell {eq.cell!r} (eigenvalues '
          f'{", ".join(f"{complex(e):.4g}" for e in eq.eigenvalues)})')
    shifted = shift_to_equilibrium(s, xs, box, u=u)
    local = restrict(shifted, box - xs[:, None])
    units = [v.unit for v in m.states]
    region = ', '.join(f'{n} in [{lo:.6g}, {hi:.6g}]{" " + un if un else ""}'
                       for n, (lo, hi), un in zip(names, box, units))
    print(f'region: the box {region} ({len(local.cells)} of {len(s.cells)} cells meet it)')
    # the best L can do: twice the slowest decay of the linearisation at the equilibrium
    r_eq = 2.0 * float(-np.max(np.real(eq.eigenvalues))) if eq.stable else 0.0
    if args.rate is not None:
        tries = [args.rate]
    else:                   # one solve when r_eq / 2 holds, else a slower rate, else none
        tries = [r_eq / 2, r_eq / 8, r_eq / 32, r_eq / 128, 0.0] if r_eq > 0 else [0.0]
    for rate in tries:
        try:
            res = pwq_lyapunov(local, bound_domain=True, rate=rate)
        except ValueError as exc:
            raise _Fail(str(exc)) from None
        if res.feasible:
            break
    print(f'piecewise-quadratic Lyapunov function (1.27)-(1.29): {res.status} '
          f'({res.solver_status}; {res.detail})')
    eq_txt = f'{", ".join(f"{v:.6g}" for v in xs)}'
    if res.feasible:
        print(f'verdict: certified: the equilibrium ({eq_txt}) is exponentially stable on the '
              'box: every trajectory that stays in the box converges to it')
        failed = ', '.join(f'{r:.4g}' for r in tries[:tries.index(rate)])
        how = '' if rate > 0 else ' (no rate asked for or certified: what the margin alone ' \
            'proves; --rate A asks for one)'
        print(f'decay rate: L(t) <= L(0) exp(-a t) with a = {res.decay_rate:.4g} 1/s (|x - x_eq| '
              f'at a/2){how}{"; not certified: " + failed + " 1/s" if failed else ""}; the '
              f'linearisation at the equilibrium allows at most {r_eq:.4g} 1/s')
        print('cells that bound the rate (least slack in L_dot <= -a L): ' + ', '.join(
            repr(n) for n, _ in res.bounding_cells(3)))
    else:
        print(f'verdict: not certified on this box (tried decay rates '
              f'{", ".join(f"{r:.4g}" for r in tries)} 1/s); a smaller --box may be')
        bad = [c.name for c in local.cells if np.max(np.real(np.linalg.eigvals(c.A))) >= 0]
        if bad:
            print(f'cells in the box whose own dynamics are not stable: {len(bad)} ('
                  + ', '.join(repr(b) for b in bad[:3]) + (', ...' if len(bad) > 3 else '') + ')')
    inside = [e for e in eqs[1:] if np.all((box[:, 0] <= np.asarray(e.x))
                                          & (np.asarray(e.x) <= box[:, 1]))]
    print('other equilibria in the box: ' + ('none' if not inside else '; '.join(
        f'({", ".join(f"{v:.6g}" for v in e.x)}) {"stable" if e.stable else "unstable"}'
        for e in inside) + ' (no certificate over a region holding them can exist)'))
    return 0 if res.status == 'feasible' else 1


# ------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='pwa', description='PWA model files: cut, info, check, '
                                'simulate, verify (see docs/tutorial.md)')
    sub = p.add_subparsers(dest='verb', required=True)
    c = sub.add_parser('cut', help='cut a Python nonlinear model into a model file')
    c.add_argument('model', help='Python file defining MODEL = NonlinearModel(...)')
    c.add_argument('-o', '--output', required=True, help='model file to write (.yaml)')
    c.add_argument('--max-error', nargs='*', metavar='NAME=VALUE',
                   help='error bound of a characteristic (overrides the file)')
    c.set_defaults(func=cmd_cut)
    i = sub.add_parser('info', help='names, units, domain, cells, sources, equilibria')
    i.add_argument('model')
    i.add_argument('--u', nargs='*', metavar='NAME=VALUE', help='constant input (default 0)')
    i.set_defaults(func=cmd_info)
    k = sub.add_parser('check', help='partition and continuity checks')
    k.add_argument('model')
    k.add_argument('--samples', type=int, default=20000, help='samples for holes')
    k.add_argument('--max-jump', type=float, default=None,
                   help='fail (exit 1) if the vector field jumps by more than this')
    k.set_defaults(func=cmd_check)
    s = sub.add_parser('simulate', help='simulate under a constant input')
    s.add_argument('model')
    s.add_argument('--x0', nargs='+', required=True, metavar='NAME=VALUE')
    s.add_argument('--u', nargs='*', metavar='NAME=VALUE', help='constant input (default 0)')
    s.add_argument('--t-end', type=float, required=True, help='horizon [s]')
    s.add_argument('--dt', type=float, default=1e-3, help='sample period [s] (1e-3)')
    s.add_argument('--plot', help='PNG of the states against time')
    s.add_argument('--csv', help='CSV: t, states, inputs, cell index')
    s.add_argument('--npz', help='NPZ: t, x, u, cell, names')
    s.add_argument('--compare', metavar='NONLINEAR.py',
                   help='also integrate the nonlinear model (solve_ivp) and report the error')
    s.set_defaults(func=cmd_simulate)
    v = sub.add_parser('verify', help='piecewise-quadratic Lyapunov function at an equilibrium')
    v.add_argument('model')
    v.add_argument('--u', nargs='*', metavar='NAME=VALUE', help='constant input (default 0)')
    v.add_argument('--x-eq', nargs='+', metavar='NAME=VALUE',
                   help='near which equilibrium (default the first found)')
    v.add_argument('--box', nargs='*', metavar='NAME=LO,HI',
                   help='state box of the certificate (default the domain)')
    v.add_argument('--rate', type=float, default=None, metavar='A',
                   help='certify this decay rate of L [1/s] (default: half the best the '
                        'linearisation allows, then an eighth, then 0)')
    v.set_defaults(func=cmd_verify)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except _Fail as exc:
        print(f'pwa {args.verb}: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:   # an output directory that does not exist, a file not writable
        print(f'pwa {args.verb}: {exc.strerror}: {exc.filename}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
