"""``design``: gain design and stability analysis from the command line (issue 6).

Subcommands::

    design poles     [--gains paper_e] [--operating printed|derived] [--out DIR]
                     [--model paper_e|paper_d]
    design place     --mode position|force --poles="-270+1255j,-270-1255j,-58,-49"
    design lyapunov  [--periods 4] [--out DIR]
    design lmi       [--case all|linear|switched|hydraulic]
                     (the tunnel-diode loop: python -m diode_circuit.pwa_model --lmi)
    design optimise  --mode position|force [--max-nfev N] [--out DIR]

Every failure the tools foresee (bad poles, an unreachable state, an infeasible SDP) ends
with ``design: error: ...`` and exit status 2, never a solver traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ['main', 'build_parser']


def _parse_poles(text: str) -> list[complex]:
    try:
        return [complex(p.strip().replace(' ', '')) for p in text.split(',') if p.strip()]
    except ValueError:
        raise ValueError(f'--poles: cannot read {text!r}; write e.g. "-270+1255j,-270-1255j,'
                         f'-58,-49"') from None


def _mode(text: str) -> int:
    from .hydraulic_models import FORCE, POSITION

    table = {'position': POSITION, 'force': FORCE, '-1': POSITION, '1': FORCE, '+1': FORCE}
    if text not in table:
        raise argparse.ArgumentTypeError(f'mode must be position or force, got {text!r}')
    return table[text]


def cmd_poles(args) -> int:
    from .paper_e import load_plant_params, report_lines, table_e2_report, write_figures

    if args.model == 'paper_d':
        return _poles_paper_d(args)
    params = load_plant_params(args.params)
    reports = table_e2_report(params, args.gains, args.operating, args.friction)
    print(f'closed-loop poles and bandwidths, gains {args.gains!r}, plant {args.params!r}, '
          f'{args.operating} operating point (E.3.5)')
    for line in report_lines(reports):
        print(line)
    if args.out:
        files = write_figures(params, Path(args.out), 'design', args.gains, args.operating,
                              args.friction)
        for f in files:
            print(f'wrote {Path(args.out) / f}')
    return 0


def _poles_paper_d(args) -> int:
    from pwa_controller.gains import GAIN_PRESETS

    from . import hydraulic_models as dm
    from .analysis import mode_report
    from .paper_d import paper_d_closed_loop, paper_d_point
    from .paper_e import load_plant_params

    params = load_plant_params('paper_d' if args.params == 'paper_e' else args.params)
    if args.gains not in GAIN_PRESETS:
        raise ValueError(f'unknown gain preset {args.gains!r}; have {sorted(GAIN_PRESETS)}')
    gs = GAIN_PRESETS[args.gains]
    print(f'Paper D closed loop (D.7)-(D.11) linearised at its steady state, gains '
          f'{args.gains!r}, plant {params.name!r}')
    for mode in (dm.POSITION, dm.FORCE):
        pt = paper_d_point(params, mode)
        rep = mode_report(paper_d_closed_loop(params, mode, gs.for_mode(mode), pt),
                          name=f'{dm.mode_name(mode)} control at {pt.cells}')
        for line in rep.lines():
            print(line)
    return 0


def cmd_place(args) -> int:
    from . import hydraulic_models as dm
    from .analysis import mode_report
    from .hydraulic_placement import place_mode
    from .paper_e import load_plant_params, mode_operating_point

    params = load_plant_params(args.params)
    consts = dm.hydraulic_constants(params)
    op = mode_operating_point(params, args.mode, args.operating, args.friction)
    res = place_mode(consts, op, _parse_poles(args.poles), u_max=args.u_max)
    print(f'{dm.mode_name(args.mode)} mode, operating point: Omega = {op.omega:.5g}, '
          f'k_s = {op.k_s:.5g}, d_s = {op.d_s:.5g} ({op.source})')
    for k, v in res.gains.items():
        print(f'  {k:>2} = {v:.6g}')
    for line in mode_report(res.closed_loop).lines():
        print(line)
    checks = [res.check]
    if args.nonlinear:
        from .hydraulic_placement import nonlinear_check

        checks.append(nonlinear_check(res.gains, args.mode, params=args.params,
                                      u_max=args.u_max))
    for chk in checks:
        print(f'scenario ({chk.description}): max |u| = {chk.u_peak:.3g} '
              f'(saturation {chk.u_max}): {"ok" if chk.within_saturation else "SATURATES"}')
    return 0 if all(c.within_saturation for c in checks) else 1


def cmd_lyapunov(args) -> int:
    from .lyapunov import periodic_switching_study

    res = periodic_switching_study(periods=args.periods, out_dir=args.out)
    for line in res.lines():
        print(line)
    return 0 if res.non_increasing else 1


def cmd_lmi(args) -> int:
    from .hydraulic_lmi import project_cases

    ok = True
    for name, res in project_cases(args.case).items():
        print(f'{name}: {res.summary()}')
        ok = ok and res.expected_ok
    return 0 if ok else 1


def cmd_optimise(args) -> int:
    from .optimise import optimise_mode

    res = optimise_mode(args.mode, max_nfev=args.max_nfev, out_dir=args.out,
                        progress=not args.quiet, start=args.start)
    for line in res.lines():
        print(line)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (also used by the tests)."""
    from .hydraulic_lmi import CASES as lmi_cases_
    p = argparse.ArgumentParser(prog='design', description=__doc__.split('\n')[0])
    sub = p.add_subparsers(dest='command', required=True)

    def common(q):
        q.add_argument('--params', default='paper_e', help='plant parameter set (load_params)')
        q.add_argument('--operating', choices=('printed', 'derived'), default='printed',
                       help="linearisation point: E.3.5's numbers or derived from the params")
        q.add_argument('--friction', choices=('asymptote', 'cell', 'tangent'),
                       default='asymptote', help='friction line for --operating derived')

    q = sub.add_parser('poles', help='closed-loop poles and bandwidths of a gain set')
    common(q)
    q.add_argument('--gains', default='paper_e', help='gain preset (GAIN_PRESETS)')
    q.add_argument('--model', choices=('paper_e', 'paper_d'), default='paper_e',
                   help='linearised loop: (E.27)-(E.35) or (D.7)-(D.11)')
    q.add_argument('--out', default=None, help='directory for the pole-zero and Bode PNGs')
    q.set_defaults(func=cmd_poles)

    q = sub.add_parser('place', help='gains of one mode from chosen poles')
    common(q)
    q.add_argument('--mode', type=_mode, required=True)
    q.add_argument('--poles', required=True,
                   help='comma-separated, rad/s; write --poles="-270+1255j,-270-1255j,-58,-49" '
                        '(with =, since the values start with a minus)')
    q.add_argument('--u-max', type=float, default=1.0, help='valve saturation (normalised)')
    q.add_argument('--nonlinear', action='store_true',
                   help='also run the design in run_loop around the full-order plant')
    q.set_defaults(func=cmd_place)

    q = sub.add_parser('lyapunov', help='multiple Lyapunov functions (E.36) at periodic '
                                        'switching (Fig. E.5)')
    q.add_argument('--periods', type=int, default=4)
    q.add_argument('--out', default=None)
    q.set_defaults(func=cmd_lyapunov)

    q = sub.add_parser('lmi', help='piecewise-quadratic Lyapunov SDP (1.27)-(1.29) on the '
                                   'linear, switched (1.14) and Paper E cases',
                       description='Piecewise-quadratic Lyapunov SDPs (1.27)-(1.29) with known '
                                   'answers. The tunnel-diode loop (B.13)-(B.18) is owned and '
                                   'run by diode_circuit: python -m diode_circuit.pwa_model '
                                   '--lmi (and the lmi-pwa reproduce entry).')
    q.add_argument('--case', default='all', choices=lmi_cases_)
    q.set_defaults(func=cmd_lmi)

    q = sub.add_parser('optimise', help='Paper D least-squares gain optimisation (D.15/D.16)')
    q.add_argument('--mode', type=_mode, required=True)
    q.add_argument('--max-nfev', type=int, default=60)
    q.add_argument('--start', default='paper', help="'paper' (D.15/D.16) or 'table' (D.1)")
    q.add_argument('--out', default=None)
    q.add_argument('--quiet', action='store_true')
    q.set_defaults(func=cmd_optimise)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``design`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f'design: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
