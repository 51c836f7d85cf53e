"""Linear models for gain design, for any system: :class:`AffineModel`.

``x_dot = A x + B w + f``, ``y = C x`` (``w`` the inputs): one cell or one mode of a
linearised model, with the extended form of (1.21)/(E.26) ``x_bar = [x; 1]`` through
:meth:`AffineModel.extended`, its equilibrium and a python-control ``StateSpace``. The
hydraulic models of Paper E built on it are :mod:`.hydraulic_models`; the tunnel-diode loop
(B.13)-(B.18) is ``diode_circuit.pwa_model``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ['AffineModel']


def _as_matrix(name: str, value, shape: tuple[int, int]) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == 1 and shape[1] == 1:
        a = a.reshape(-1, 1)
    if a.shape != shape:
        raise ValueError(f'{name} has shape {a.shape}, expected {shape}')
    if not np.all(np.isfinite(a)):
        raise ValueError(f'{name} has non-finite entries')
    return a


@dataclass(frozen=True)
class AffineModel:
    """``x_dot = A x + B w + f``, ``y = C x``: one cell / one mode of a linearised model.

    Parameters
    ----------
    A : (n, n) array
    B : (n, m) array
        Input matrix; the columns are named by ``inputs``.
    f : (n,) array
        Affine term.
    C : (p, n) array
    states, inputs, outputs : tuple of str
        Names (with units) for reports and error messages.
    name : str
        What the model is, with its source (equation numbers).
    """

    A: np.ndarray
    B: np.ndarray
    f: np.ndarray
    C: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    name: str = ''

    def __post_init__(self) -> None:
        n = len(self.states)
        m = len(self.inputs)
        p = len(self.outputs)
        label = self.name or 'AffineModel'
        object.__setattr__(self, 'A', _as_matrix(f'{label}: A', self.A, (n, n)))
        object.__setattr__(self, 'B', _as_matrix(f'{label}: B', self.B, (n, m)))
        object.__setattr__(self, 'f', _as_matrix(f'{label}: f', self.f, (n, 1)).ravel())
        object.__setattr__(self, 'C', _as_matrix(f'{label}: C', self.C, (p, n)))

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    def extended(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The extended form (1.22)/(E.26): ``A_bar = [[A, f], [0, 0]]``, ``B_bar``, ``C_bar``."""
        n = self.n
        a_bar = np.zeros((n + 1, n + 1))
        a_bar[:n, :n] = self.A
        a_bar[:n, n] = self.f
        b_bar = np.vstack([self.B, np.zeros((1, self.B.shape[1]))])
        c_bar = np.hstack([self.C, np.zeros((self.C.shape[0], 1))])
        return a_bar, b_bar, c_bar

    def equilibrium(self, w: Sequence[float] | float) -> np.ndarray:
        """The state where ``A x + B w + f = 0``; ValueError if ``A`` is singular there."""
        w = np.atleast_1d(np.asarray(w, float))
        if w.shape != (self.B.shape[1],):
            raise ValueError(f'{self.name}: {w.size} inputs given, model has {self.B.shape[1]} '
                             f'({", ".join(self.inputs)})')
        rhs = -(self.B @ w + self.f)
        # balance first: the hydraulic rows span twelve decades
        _, (scale, _) = scipy.linalg.matrix_balance(self.A, permute=False, separate=True)
        Ab = self.A * scale[np.newaxis, :] / scale[:, np.newaxis]
        rb = rhs / scale
        sol_b, *_ = np.linalg.lstsq(Ab, rb, rcond=None)
        resid = np.linalg.norm(Ab @ sol_b - rb)
        tol = 1e-9 * max(np.linalg.norm(Ab) * np.linalg.norm(sol_b), np.linalg.norm(rb), 1e-300)
        if resid > tol:
            raise ValueError(f'{self.name}: no equilibrium for inputs {w.tolist()} '
                             '(A is singular and the affine part is not in its range)')
        return sol_b * scale

    def to_ss(self, input_index: int = 0, output_index: int = 0):
        """A python-control ``StateSpace`` from one input to one output (affine part dropped)."""
        import control  # python-control: LTI objects, poles, zeros, frequency response

        return control.ss(self.A, self.B[:, [input_index]], self.C[[output_index], :], 0.0)
