"""Second-order low-pass filter on the control value (D.3.3, E.3.3, Chapter 3.2).

The thesis filters the control value after the dead-zone compensator with a second-order
low-pass at 100 Hz, sampled at 2 kHz; the filter type is not printed. We use a Butterworth
(maximally flat, Q = 1/sqrt(2)) biquad from the bilinear transform with the cut-off
pre-warped: :func:`butter2` is the closed form of ``scipy.signal.butter(2, fc, fs=fs)`` (the
test checks the two agree to 1e-15; importing scipy.signal costs a node ~1 s of start-up),
run as a direct-form-II-transposed
recursion on Python floats (one call per control step; numpy per-sample calls would cost more
than the arithmetic). The filter state is never touched by a mode switch: only
:meth:`SecondOrderLowPass.reset` clears it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['SecondOrderLowPass', 'butter2']


def butter2(cutoff_hz: float, sample_rate_hz: float) -> tuple[tuple[float, float, float],
                                                              tuple[float, float, float]]:
    """``(b, a)`` of the second-order Butterworth low-pass by the bilinear transform with
    the cut-off pre-warped, ``K = tan(pi fc / fs)``: ``b = K^2 (1, 2, 1) / n``,
    ``a = (1, 2 (K^2 - 1) / n, (1 - sqrt2 K + K^2) / n)``, ``n = 1 + sqrt2 K + K^2``
    (what ``scipy.signal.butter(2, fc, 'low', fs=fs)`` computes through its poles)."""
    k = math.tan(math.pi * cutoff_hz / sample_rate_hz)
    kk = k * k
    r2 = math.sqrt(2.0)
    inv = 1.0 / (1.0 + r2 * k + kk)
    b0 = kk * inv
    return (b0, 2.0 * b0, b0), (1.0, 2.0 * (kk - 1.0) * inv, (1.0 - r2 * k + kk) * inv)


class SecondOrderLowPass:
    """Discrete second-order Butterworth low-pass.

    Parameters
    ----------
    cutoff_hz : float
        -3 dB cut-off frequency [Hz]; default 100 Hz (D.3.3, E.3.3).
    sample_rate_hz : float
        Sampling rate [Hz]; default 2000 Hz (C.5, E.2.1).

    Raises
    ------
    ValueError
        If the cut-off is not positive or not below the Nyquist frequency, or a rate is not
        finite and positive.
    """

    def __init__(self, cutoff_hz: float = 100.0, sample_rate_hz: float = 2000.0) -> None:
        fc = float(cutoff_hz)
        fs = float(sample_rate_hz)
        if not (math.isfinite(fs) and fs > 0.0):
            raise ValueError(f'SecondOrderLowPass: sample_rate_hz must be finite and > 0, '
                             f'got {sample_rate_hz!r}')
        if not (math.isfinite(fc) and fc > 0.0):
            raise ValueError(f'SecondOrderLowPass: cutoff_hz must be finite and > 0, '
                             f'got {cutoff_hz!r}')
        if fc >= 0.5 * fs:
            raise ValueError(f'SecondOrderLowPass: cutoff_hz = {fc} Hz is at or above the '
                             f'Nyquist frequency {0.5 * fs} Hz of sample_rate_hz = {fs} Hz')
        self.cutoff_hz = fc
        self.sample_rate_hz = fs
        self.b, self.a = butter2(fc, fs)   # a[0] == 1
        self._z1 = 0.0
        self._z2 = 0.0

    @property
    def dt(self) -> float:
        """Sampling period [s] the filter was designed for."""
        return 1.0 / self.sample_rate_hz

    def reset(self, value: float = 0.0) -> None:
        """Clear the state so that a constant input ``value`` gives output ``value`` at once."""
        v = float(value)
        _, b1, b2 = self.b
        _, a1, a2 = self.a
        # steady state of the DF2T recursion with input = output = v (unity DC gain)
        self._z2 = (b2 - a2) * v
        self._z1 = (b1 - a1) * v + self._z2

    def step(self, value: float) -> float:
        """Filter one sample and return the output.

        Raises
        ------
        ValueError
            ``value`` is NaN or infinite (the state is left as it was), or the output
            overflows (the state is reset to 0): the filter never holds a non-finite state.
        """
        if not math.isfinite(value):
            raise ValueError(f'SecondOrderLowPass.step: input {value!r} is not finite')
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        y = b0 * value + self._z1
        z1 = b1 * value - a1 * y + self._z2
        z2 = b2 * value - a2 * y
        if not (math.isfinite(y) and math.isfinite(z1) and math.isfinite(z2)):
            self.reset(0.0)
            raise ValueError(f'SecondOrderLowPass.step: input {value!r} overflows the filter '
                             '(state reset to 0)')
        self._z1 = z1
        self._z2 = z2
        return y

    __call__ = step

    def filter(self, values) -> np.ndarray:
        """Filter a whole sequence from the current state (state is advanced)."""
        return np.array([self.step(float(v)) for v in np.asarray(values, float)])

    def frequency_response(self, freqs_hz) -> np.ndarray:
        """Complex frequency response at ``freqs_hz``."""
        from scipy import signal

        _, h = signal.freqz(self.b, self.a, worN=np.asarray(freqs_hz, float),
                            fs=self.sample_rate_hz)
        return h
