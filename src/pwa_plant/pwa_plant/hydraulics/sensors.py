"""The rig's sensors: 16-bit A/D over each sensor's range (C.5, Table F.3), settable noise.

``SensorConfig()`` (the default) is quantised but noise-free; ``SensorConfig.rig()`` adds the
force noise of D.3.4 (Gaussian, standard deviation :data:`FORCE_NOISE_STD` = 350 N: D.3.4
reports peaks "of up to 1500 N in either direction"; the largest of the ~2e4 samples of a run
is about 4.3 standard deviations, so 1500 / 4.3 = 350 N); ``SensorConfig.ideal()`` passes
the true values through (this is what ``HydraulicPlant(sensors=None)`` uses). ``p_l`` is not
a sensor of its own: it is the difference of the two measured chamber pressures, as on the
rig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ['FORCE_NOISE_STD', 'MEASUREMENT_FIELDS', 'MEASUREMENT_UNITS', 'SensorConfig',
           'DEFAULT_RANGES']

#: N, force-sensor noise std derived from D.3.4 (module docstring); the one value every
#: noisy run uses (scenarios, the Paper D optimisation).
FORCE_NOISE_STD = 350.0

MEASUREMENT_FIELDS = ('x', 'x_dot', 'p_a', 'p_b', 'p_l', 'f_l', 'spool')
MEASUREMENT_UNITS = ('m', 'm/s', 'Pa', 'Pa', 'Pa', 'N', '1')

# (low, high) of each channel; p_l is derived from p_a and p_b.
DEFAULT_RANGES = (
    (0.0, 0.25),        # x: linear potentiometer, 250 mm over 0-10 V (Table F.2/F.3)
    (-1.0, 1.0),        # x_dot: no sensor on the rig; a virtual +-1 m/s channel (assumed)
    (0.0, 250e5),       # p_a: Danfoss MBS 1250, 4-20 mA; 0-250 bar assumed (not printed)
    (0.0, 250e5),       # p_b: as p_a
    (-250e5, 250e5),    # p_l = p_a - p_b (derived, not quantised again)
    (-20e3, 20e3),      # f_l: HBM S9M/20 kN (Table F.2)
    (-1.0, 1.0),        # spool: servo-valve spool monitor, 4-20 mA = -100..100 % (Table F.3)
)


@dataclass(frozen=True)
class SensorConfig:
    """Sampling model of the measurement vector (MEASUREMENT_FIELDS order).

    Attributes
    ----------
    ranges : tuple of (float, float)
        Each channel's (low, high) in SI units; values beyond saturate (counted).
    noise : tuple of float
        Standard deviation of additive Gaussian noise per channel (SI units).
    bits : int
        A/D resolution (16, C.5); 0 disables quantisation.
    """

    ranges: tuple[tuple[float, float], ...] = DEFAULT_RANGES
    noise: tuple[float, ...] = (0.0,) * 7
    bits: int = 16

    def __post_init__(self) -> None:
        n = len(MEASUREMENT_FIELDS)
        ranges = tuple((float(lo), float(hi)) for lo, hi in self.ranges)
        noise = tuple(float(s) for s in self.noise)
        object.__setattr__(self, 'ranges', ranges)
        object.__setattr__(self, 'noise', noise)
        if len(ranges) != n or len(noise) != n:
            raise ValueError(f'SensorConfig: need {n} ranges and {n} noise levels '
                             f'({", ".join(MEASUREMENT_FIELDS)})')
        for name, (lo, hi), s in zip(MEASUREMENT_FIELDS, ranges, noise):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f'SensorConfig: range of {name} must have low < high, '
                                 f'got ({lo}, {hi})')
            if not (math.isfinite(s) and s >= 0):
                raise ValueError(f'SensorConfig: noise of {name} must be >= 0, got {s}')
        if not isinstance(self.bits, int) or not 0 <= self.bits <= 32:
            raise ValueError(f'SensorConfig: bits must be an int in [0, 32], got {self.bits}')
        object.__setattr__(self, '_lo', tuple(r[0] for r in ranges))
        object.__setattr__(self, '_hi', tuple(r[1] for r in ranges))
        object.__setattr__(self, '_q', self.quanta)
        object.__setattr__(self, '_noisy', any(s > 0 for s in noise))

    @classmethod
    def ideal(cls) -> SensorConfig:
        """No noise, no quantisation (the ranges still apply)."""
        return cls(bits=0, ranges=tuple((-1e30, 1e30) for _ in MEASUREMENT_FIELDS))

    @classmethod
    def rig(cls, force_noise: float = FORCE_NOISE_STD, **noise: float) -> SensorConfig:
        """16-bit channels with the force noise of D.3.4 (std ``force_noise`` N).

        Other channels' noise by keyword, e.g. ``p_a=2e4``.
        """
        levels = dict.fromkeys(MEASUREMENT_FIELDS, 0.0)
        levels['f_l'] = force_noise
        for key, value in noise.items():
            if key not in levels:
                raise ValueError(f'SensorConfig.rig: unknown channel {key!r}')
            levels[key] = value
        return cls(noise=tuple(levels[k] for k in MEASUREMENT_FIELDS))

    @property
    def quanta(self) -> tuple[float, ...]:
        """The A/D step of each channel (0 if not quantised)."""
        if self.bits == 0:
            return (0.0,) * len(MEASUREMENT_FIELDS)
        return tuple((hi - lo) / (2 ** self.bits) for lo, hi in self.ranges)

    def sample(self, true, rng: np.random.Generator) -> tuple[np.ndarray, int]:
        """Measured vector for the true one; returns ``(y, n_saturated)``.

        :meth:`sample_values` as an array.
        """
        y, sat = self.sample_values(true, rng)
        return np.array(y), sat

    def sample_values(self, true, rng: np.random.Generator) -> tuple[list[float], int]:
        """Measured values (a list) for the true ones; returns ``(y, n_saturated)``.

        Noise is drawn for all channels at once whenever any channel has noise (one call of
        ``rng.standard_normal(7)`` per sample), so a seeded generator repeats a run exactly.
        ``p_l`` is recomputed as ``p_a - p_b``. Scalar code: this runs every control period.
        """
        lo, hi, q, noise = self._lo, self._hi, self._q, self.noise
        vals = true if isinstance(true, list) else [float(v) for v in true]
        if self._noisy:
            z = rng.standard_normal(len(vals)).tolist()
            vals = [v + s * w for v, s, w in zip(vals, noise, z)]
        sat = 0
        out = []
        for v, a, b, d in zip(vals, lo, hi, q):
            if v < a:
                v = a
                sat += 1
            elif v > b:
                v = b
                sat += 1
            if d:
                v = a + math.floor((v - a) / d + 0.5) * d
            out.append(v)
        out[4] = out[2] - out[3]
        return out, sat
