"""Poles, zeros, bandwidth and the plots of Figs. 4.1, E.3 and E.4 for linearised models.

python-control does the frequency response and the -3 dB bandwidth (``control.bandwidth`` on
the minimal transfer function); the poles kept are the eigenvalues that are both
controllable and observable (PBH test on a balanced realisation), i.e. those a pole-zero
plot of the transfer function ``r -> y`` shows. The eigenvalues dropped are reported too:
in the extended form (E.26) the constant state ``1`` contributes an eigenvalue 0, in
position mode the load force ``F_L`` (no dynamics, E.29) another, in force mode the
position ``x`` (not fed back when K1 = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .models import AffineModel

__all__ = ['ModeReport', 'balanced', 'minimal_poles', 'invariant_zeros', 'transfer_function',
           'bandwidth_hz', 'mode_report', 'plot_pole_zero', 'plot_bode']


def balanced(A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """Diagonal similarity that balances ``A`` (scipy ``matrix_balance``): returns A, B, C, T.

    The hydraulic models mix metres with pascals (entries from 1 to 1e12); balancing makes
    rank decisions and eigenvalue computations well conditioned without changing the system.
    """
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return Ti @ A @ T, Ti @ B, C @ T, T


def _rank(M: np.ndarray, rtol: float) -> int:
    s = np.linalg.svd(M, compute_uv=False)
    if s.size == 0 or s[0] == 0:
        return 0
    return int(np.sum(s > rtol * s[0]))


def minimal_poles(model: AffineModel, input_index: int = 0, output_index: int = 0,
                  rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of ``A`` split into (kept, dropped) by the PBH test.

    For an eigenvalue ``lam`` (a cluster of equal eigenvalues), ``n - rank([A - lam I, B])``
    copies are uncontrollable and ``n - rank([A - lam I; C])`` unobservable; the larger of
    the two counts is dropped (for the models here the uncontrollable and unobservable
    directions of one cluster do not overlap). Ranks are taken on the balanced realisation
    with the relative tolerance ``rtol``.
    """
    A, B, C, _ = balanced(model.A, model.B[:, [input_index]], model.C[[output_index], :])
    n = A.shape[0]
    eig = np.linalg.eigvals(A)
    scale = max(1.0, float(np.max(np.abs(eig))))
    order = np.argsort(np.abs(eig))
    used = np.zeros(n, bool)
    kept: list[complex] = []
    dropped: list[complex] = []
    for i in order:
        if used[i]:
            continue
        cluster = [j for j in range(n) if not used[j]
                   and abs(eig[j] - eig[i]) <= 1e-7 * scale]
        for j in cluster:
            used[j] = True
        lam = np.mean(eig[cluster])
        M = A - lam * np.eye(n)
        unc = n - _rank(np.hstack([M, B]), rtol)
        uno = n - _rank(np.vstack([M, C]), rtol)
        drop = min(len(cluster), max(unc, uno))
        dropped.extend([lam] * drop)
        kept.extend([lam] * (len(cluster) - drop))
    return _tidy(kept), _tidy(dropped)


def _tidy(values) -> np.ndarray:
    v = np.asarray(values, complex)
    v = np.where(np.abs(v.imag) <= 1e-9 * np.maximum(1.0, np.abs(v)), v.real + 0j, v)
    return v[np.lexsort((v.imag, v.real))] if v.size else v


def invariant_zeros(model: AffineModel, input_index: int = 0,
                    output_index: int = 0) -> np.ndarray:
    """Finite transmission zeros of ``r -> y``: generalised eigenvalues of the Rosenbrock pencil.

    Zeros that cancel a dropped (uncontrollable/unobservable) eigenvalue are removed.
    """
    A, B, C, _ = balanced(model.A, model.B[:, [input_index]], model.C[[output_index], :])
    n = A.shape[0]
    M = np.block([[A, B], [C, np.zeros((1, 1))]])
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    w = scipy.linalg.eigvals(M, N)
    w = w[np.isfinite(w)]
    scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(A)))))
    w = w[np.abs(w) < 1e6 * scale]
    _, dropped = minimal_poles(model, input_index, output_index)
    out = list(w)
    for lam in dropped:
        if out:
            j = int(np.argmin(np.abs(np.asarray(out) - lam)))
            if abs(out[j] - lam) <= 1e-6 * scale:
                out.pop(j)
    return _tidy(out)


def transfer_function(model: AffineModel, input_index: int = 0, output_index: int = 0):
    """The minimal python-control ``TransferFunction`` ``r -> y`` (balanced ss2tf + minreal)."""
    import control

    A, B, C, _ = balanced(model.A, model.B[:, [input_index]], model.C[[output_index], :])
    tf = control.ss2tf(control.ss(A, B, C, 0.0))
    return tf.minreal(tol=1e-6)


def bandwidth_hz(model: AffineModel, input_index: int = 0, output_index: int = 0,
                 db_drop: float = -3.0) -> float:
    """First frequency where ``|H(j w)|`` falls ``db_drop`` dB below the DC gain, in Hz.

    Uses ``control.bandwidth`` on :func:`transfer_function`; ValueError if the DC gain is
    zero or infinite (no bandwidth defined).
    """
    import control

    tf = transfer_function(model, input_index, output_index)
    dc = complex(np.squeeze(control.dcgain(tf)))
    if not np.isfinite(abs(dc)) or abs(dc) == 0:
        raise ValueError(f'{model.name}: DC gain {dc} - the bandwidth is not defined')
    bw = control.bandwidth(tf, dbdrop=db_drop)
    return float(bw) / (2 * np.pi)


@dataclass(frozen=True)
class ModeReport:
    """What :func:`mode_report` finds for one closed-loop mode."""

    name: str
    poles: np.ndarray           # rad/s, controllable and observable
    dropped: np.ndarray         # rad/s, eigenvalues not seen from r to y
    zeros: np.ndarray           # rad/s
    dc_gain: float
    bandwidth_hz: float
    stable: bool

    def lines(self) -> list[str]:
        """Human-readable lines for the CLI."""
        def fmt(z):
            return (f'{z.real:.6g}' if z.imag == 0 else f'{z.real:.6g} {z.imag:+.6g}j')
        out = [f'{self.name}:',
               '  poles [rad/s]:   ' + ', '.join(fmt(z) for z in self.poles),
               '  zeros [rad/s]:   ' + (', '.join(fmt(z) for z in self.zeros) or 'none'),
               '  not seen r->y:   ' + (', '.join(fmt(z) for z in self.dropped) or 'none'),
               f'  DC gain:         {self.dc_gain:.6g}',
               f'  bandwidth -3 dB: {self.bandwidth_hz:.4g} Hz',
               f'  stable:          {"yes" if self.stable else "NO"}']
        return out


def mode_report(model: AffineModel, name: str | None = None) -> ModeReport:
    """Poles, zeros, DC gain, -3 dB bandwidth and stability of ``r -> y``."""
    import control

    kept, dropped = minimal_poles(model)
    zeros = invariant_zeros(model)
    tf = transfer_function(model)
    dc = float(np.real(np.squeeze(control.dcgain(tf))))
    try:
        bw = bandwidth_hz(model)
    except ValueError:
        bw = float('nan')
    stable = bool(np.all(kept.real < 0))
    return ModeReport(name or model.name, kept, dropped, zeros, dc, bw, stable)


def plot_pole_zero(groups: dict[str, dict[str, np.ndarray]], path, title: str = '') -> None:
    """Pole-zero map: ``groups[label] = {'poles': ..., 'zeros': ...}`` -> PNG at ``path``.

    Two panels: the whole map, and a zoom on the dominant region (Figs. 4.1, E.3).
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    dom = []
    for ax_i, ax in enumerate(axes):
        for i, (label, g) in enumerate(groups.items()):
            col = colors[i % len(colors)]
            p = np.asarray(g.get('poles', []), complex)
            z = np.asarray(g.get('zeros', []), complex)
            ax.plot(p.real, p.imag, 'x', color=col, ms=9, mew=2,
                    label=f'{label} poles' if ax_i == 0 else None)
            if z.size:
                ax.plot(z.real, z.imag, 'o', mfc='none', color=col, ms=8,
                        label=f'{label} zeros' if ax_i == 0 else None)
            if ax_i == 0:
                dom.extend(np.abs(p[np.abs(p) > 0]).tolist())
        ax.axhline(0, color='0.6', lw=0.8)
        ax.axvline(0, color='0.6', lw=0.8)
        ax.set_xlabel('Re [rad/s]')
        ax.set_ylabel('Im [rad/s]')
        ax.grid(True, alpha=0.3)
    if dom:
        r = 3.0 * float(np.min(dom))
        axes[1].set_xlim(-2.5 * r, 0.3 * r)
        axes[1].set_ylim(-r, r)
        axes[1].set_title('zoom on the dominant poles')
    axes[0].set_title(title or 'pole-zero map')
    axes[0].legend(fontsize=8, loc='best')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_bode(models: dict[str, AffineModel], path, title: str = '',
              omega: np.ndarray | None = None) -> dict[str, float]:
    """Bode diagram ``r -> y`` of each model with its -3 dB bandwidth marked (Fig. E.4).

    Returns the bandwidths in Hz by label.
    """
    import control
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    if omega is None:
        omega = np.logspace(-1, 5, 800)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    out = {}
    for label, model in models.items():
        tf = transfer_function(model)
        resp = control.frequency_response(tf, omega)
        h = np.squeeze(resp.magnitude) * np.exp(1j * np.squeeze(resp.phase))
        mag = np.abs(h)
        phase = np.unwrap(np.angle(h))
        hz = omega / (2 * np.pi)
        line, = ax_m.semilogx(hz, 20 * np.log10(mag), label=label)
        ax_p.semilogx(hz, np.degrees(phase), color=line.get_color())
        bw = bandwidth_hz(model)
        out[label] = bw
        ax_m.axvline(bw, color=line.get_color(), ls='--', lw=0.8)
        ax_m.annotate(f'{bw:.3g} Hz', (bw, -3), color=line.get_color(), fontsize=8,
                      xytext=(4, 6), textcoords='offset points')
    ax_m.axhline(-3, color='0.6', lw=0.8, ls=':')
    ax_m.set_ylabel('magnitude [dB]')
    ax_p.set_ylabel('phase [deg]')
    ax_p.set_xlabel('frequency [Hz]')
    ax_m.set_title(title or 'closed-loop Bode diagram r -> y')
    ax_m.legend(fontsize=8)
    for ax in (ax_m, ax_p):
        ax.grid(True, which='both', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return out
