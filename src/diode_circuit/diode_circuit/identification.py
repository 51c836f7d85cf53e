"""Identification of the diode characteristic as in A.4 / B.4, on a simulated rig.

The rig (Fig. A.2 with R, L, C taken out): the diode in series with a 1 ohm shunt, driven by
the D/A output ``u``; an integrator ``u_dot = K_I (r - v_meas)`` makes the diode voltage follow
a sine reference (Table A.3 / B.3). Both channels are 16-bit over +-11 V, with noise; the
current is the shunt voltage. The processing is the thesis' own:

1. FFT of both signals (:func:`spectra`),
2. FIR low-pass, order 512, 30 Hz for EM.2 (:func:`lowpass`), cut to full periods,
3. averaging of all periods of all trials in 1 mV bins over 0-0.5 V (:func:`bin_average`),
4. shift so the characteristic starts at 0 V (:func:`zero_shift`),
5. least-squares fit of kappa_1..kappa_5 (:func:`fit_polynomial`).

Run ``python -m diode_circuit.identification`` to regenerate ``data/diode_kappa.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import yaml
from scipy import signal

from .diode import DIODE_RANGE, DiodePolynomial, load_datasheet
from .physical_diode import load_physical_diode

__all__ = ['IdentificationResult', 'RigConfig', 'RunConfig', 'bin_average', 'datasheet_error',
           'fit_polynomial',
           'identify', 'load_runs', 'lowpass', 'measure_run', 'project_kappa', 'spectra',
           'zero_shift']


@dataclass(frozen=True)
class RunConfig:
    """One identification configuration of Table A.3 / B.3."""

    name: str
    amplitude: float    # V
    offset: float       # V
    frequency: float    # Hz
    integrator: float   # 1/s, K_I of u_dot = K_I (r - v)


@dataclass(frozen=True)
class RigConfig:
    """The simulated measuring rig and the processing settings (``identification_runs.yaml``)."""

    sample_rate: float = 2000.0     # Hz, recorded (and processed) rate
    loop_rate: float = 20000.0      # Hz, rate of the integrator loop (K_I dt < 2 for EM.3)
    shunt: float = 1.0              # ohm
    adc_range: float = 11.0         # V (+-)
    adc_bits: int = 16
    dac_range: float = 10.0         # V (+-)
    voltage_noise: float = 2e-4     # V rms
    current_noise: float = 1e-3     # V rms across the shunt
    voltage_bias: float = 4e-3      # V
    seed: int = 8
    trials: int = 10
    periods: int = 10
    fir_order: int = 512
    cutoff_per_frequency: float = 3.0
    bin_width: float = 1e-3         # V
    bin_range: tuple[float, float] = DIODE_RANGE

    def __post_init__(self) -> None:
        for name in ('sample_rate', 'loop_rate', 'shunt', 'adc_range', 'dac_range', 'bin_width'):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f'RigConfig: {name} = {v!r} must be finite and positive')
        for name in ('voltage_noise', 'current_noise'):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f'RigConfig: {name} = {v!r} must be finite and >= 0')
        if self.trials < 1 or self.periods < 2:
            raise ValueError(f'RigConfig: trials = {self.trials}, periods = {self.periods}; '
                             'need at least 1 trial of 2 periods')


def load_runs() -> tuple[dict[str, RunConfig], RigConfig]:
    """Table B.3's runs and the rig/processing settings of ``data/identification_runs.yaml``."""
    path = resources.files('diode_circuit').joinpath('data', 'identification_runs.yaml')
    with path.open('r') as f:
        d = yaml.safe_load(f)
    runs = {k: RunConfig(k, **v) for k, v in d['runs'].items()}
    rig = RigConfig(**d['rig'], trials=d['trials'], periods=d['periods'],
                    fir_order=d['fir_order'], cutoff_per_frequency=d['cutoff_per_frequency'],
                    bin_width=d['bin_width'], bin_range=tuple(d['bin_range']))
    return runs, rig


def _quantise(x: np.ndarray, full_range: float, bits: int) -> np.ndarray:
    lsb = 2.0 * full_range / 2 ** bits
    return np.clip(np.round(x / lsb) * lsb, -full_range, full_range)


def measure_run(h, run: RunConfig, rig: RigConfig, rng: np.random.Generator,
                settle_periods: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One trial: the integrator loop on the diode + shunt, sampled at ``rig.sample_rate``.

    The diode and shunt are static (no L, C): ``u = v_D + R_s h(v_D)`` is solved for ``v_D``
    (monotonic while ``R_s h' > -1``). Returns ``(t, v_meas, i_meas)`` after
    ``settle_periods`` periods of run-in, ``rig.periods`` periods plus the FIR run-in long.
    """
    fs = rig.sample_rate
    sub = int(round(rig.loop_rate / fs))
    if sub < 1 or abs(sub * fs - rig.loop_rate) > 1e-9 * rig.loop_rate:
        raise ValueError(f'measure_run: loop_rate = {rig.loop_rate!r} Hz must be a multiple '
                         f'of sample_rate = {fs!r} Hz')
    dt = 1.0 / rig.loop_rate
    if run.integrator * dt >= 2.0:
        raise ValueError(f'measure_run: {run.name}: integrator {run.integrator!r} 1/s is '
                         f'unstable at a loop rate of {rig.loop_rate:g} Hz')
    n_per = rig.loop_rate / run.frequency
    # "at least 10 periods" (B.4): extend short runs by the FIR run-in so 10 remain
    periods = rig.periods + int(np.ceil(rig.fir_order * sub / n_per))
    n_total = int(round((periods + settle_periods) * n_per))
    v_grid = np.linspace(-0.2, 1.2, 28001)
    u_grid = v_grid + rig.shunt * np.asarray(h(v_grid))
    if np.any(np.diff(u_grid) < -1e-4):   # tolerate the PWA model's < 0.1 mA jumps
        raise ValueError('measure_run: v + R_shunt h(v) is not monotonic; the integrator '
                         'rig cannot trace this characteristic')
    u_grid = np.maximum.accumulate(u_grid) + 1e-12 * np.arange(u_grid.size)
    t = np.arange(n_total) * dt
    r = run.offset + run.amplitude * np.sin(2 * np.pi * run.frequency * t)
    v_true = np.empty(n_total)
    v_meas = np.empty(n_total)
    u = 0.0
    nv = rng.normal(0.0, rig.voltage_noise, n_total) + rig.voltage_bias
    dac_lsb = 2.0 * rig.dac_range / 2 ** rig.adc_bits
    adc_lsb = 2.0 * rig.adc_range / 2 ** rig.adc_bits
    gain = run.integrator * dt
    for k in range(n_total):
        u_out = min(max(round(u / dac_lsb) * dac_lsb, -rig.dac_range), rig.dac_range)
        vt = float(np.interp(u_out, u_grid, v_grid))
        v_true[k] = vt
        vm = round((vt + nv[k]) / adc_lsb) * adc_lsb
        v_meas[k] = vm
        u += gain * (r[k] - vm)
    i_true = np.asarray(h(v_true))
    shunt_v = rig.shunt * i_true + rng.normal(0.0, rig.current_noise, n_total)
    i_meas = _quantise(shunt_v, rig.adc_range, rig.adc_bits) / rig.shunt
    start = int(round(settle_periods * n_per))
    keep = slice(start, None, sub)
    return t[keep] - t[start], v_meas[keep], i_meas[keep]


def spectra(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum ``(f, |X|)`` of ``x`` (mean removed)."""
    x = np.asarray(x, float) - np.mean(x)
    amp = np.abs(np.fft.rfft(x)) * 2.0 / x.size
    return np.fft.rfftfreq(x.size, 1.0 / fs), amp


def lowpass(x: np.ndarray, fs: float, cutoff: float, order: int = 512) -> np.ndarray:
    """Causal linear-phase FIR low-pass (window method), delay compensated.

    The first ``order`` samples (filter run-in) are dropped, and the output is re-aligned by
    the group delay ``order / 2`` so both signals stay paired sample by sample.
    """
    if not 0 < cutoff < fs / 2:
        raise ValueError(f'lowpass: cutoff = {cutoff!r} Hz must lie in (0, {fs / 2:g}) Hz')
    taps = signal.firwin(order + 1, cutoff, fs=fs)
    y = signal.lfilter(taps, 1.0, np.asarray(x, float))
    return y[order:]   # y[order + j] estimates x[order/2 + j]


def bin_average(v: np.ndarray, i: np.ndarray, width: float = 1e-3,
                v_range: tuple[float, float] = DIODE_RANGE) -> tuple[np.ndarray, np.ndarray]:
    """Average ``v`` and ``i`` within bins of ``width`` over ``v_range``; empty bins dropped."""
    edges = np.arange(v_range[0], v_range[1] + 0.5 * width, width)
    idx = np.digitize(v, edges) - 1
    ok = (idx >= 0) & (idx < edges.size - 1)
    n = np.bincount(idx[ok], minlength=edges.size - 1)
    sv = np.bincount(idx[ok], weights=v[ok], minlength=edges.size - 1)
    si = np.bincount(idx[ok], weights=i[ok], minlength=edges.size - 1)
    keep = n > 0
    return sv[keep] / n[keep], si[keep] / n[keep]


def zero_shift(v: np.ndarray, i: np.ndarray) -> tuple[np.ndarray, float]:
    """Shift ``v`` so the characteristic starts at 0 V (A.4: "shifted to start at 0V").

    Read literally: the first averaged point is moved to 0 V. This removes the shunt's bias
    when the sweep reaches the diode's zero-current point; when the integrator lag keeps the
    sweep above it (EM.1, EM.2 here), it shifts too far, and the selection by the data-sheet
    points (:func:`datasheet_error`) rejects that run. Returns ``(v_shifted, shift)``.
    """
    shift = float(v[0])
    return v - shift, shift


def datasheet_error(h) -> float:
    """RMS current error [A] of ``h`` at the three data-sheet points of Table A.2 / B.2:
    the thesis' criterion for choosing among EM.1-EM.3 (B.4)."""
    ds = load_datasheet()
    v = np.array([ds.peak_v, ds.valley_v, ds.forward_v])
    i = np.array([ds.peak_i, ds.valley_i, ds.forward_i])
    return float(np.sqrt(np.mean((np.asarray(h(v)) - i) ** 2)))


def fit_polynomial(v: np.ndarray, i: np.ndarray) -> DiodePolynomial:
    """Least-squares kappa_1..kappa_5 of (2.7) (no constant term: ``h(0) = 0``)."""
    a = np.vander(np.asarray(v, float), 6, increasing=True)[:, 1:]
    kappa, *_ = np.linalg.lstsq(a, np.asarray(i, float), rcond=None)
    return DiodePolynomial(tuple(kappa))


@dataclass
class IdentificationResult:
    """Outcome of :func:`identify` for one run."""

    run: RunConfig
    v: np.ndarray                 # V, binned and shifted
    i: np.ndarray                 # A, binned
    shift: float                  # V, subtracted by the zero shift
    polynomial: DiodePolynomial
    example: dict = field(default_factory=dict)   # one raw trial and its spectra, for plots

    def max_error(self, h, v_range: tuple[float, float] = DIODE_RANGE) -> float:
        """Largest ``|fit - h|`` [A] on ``v_range``."""
        v = np.linspace(*v_range, 2001)
        return float(np.max(np.abs(self.polynomial(v) - np.asarray(h(v)))))


def identify(h, run: RunConfig, rig: RigConfig, trials: int | None = None) -> IdentificationResult:
    """The whole A.4 pipeline on ``trials`` simulated trials of ``run`` (default: the rig's)."""
    rng = np.random.default_rng([rig.seed, int(run.frequency), int(run.integrator)])
    trials = rig.trials if trials is None else trials
    fs = rig.sample_rate
    n_per = fs / run.frequency
    cutoff = rig.cutoff_per_frequency * run.frequency
    vs, is_ = [], []
    example: dict = {}
    for trial in range(trials):
        t, v, i = measure_run(h, run, rig, rng)
        vf = lowpass(v, fs, cutoff, rig.fir_order)
        i_f = lowpass(i, fs, cutoff, rig.fir_order)
        n_full = int(np.floor(vf.size / n_per) * n_per)
        if n_full < n_per:
            raise ValueError(f'identify: {run.name}: {rig.periods} periods are too short for '
                             f'a FIR filter of order {rig.fir_order} at {fs:g} Hz')
        vs.append(vf[:n_full])
        is_.append(i_f[:n_full])
        if trial == 0:
            fv, av = spectra(v, fs)
            _, ai = spectra(i, fs)
            example = {'t': t, 'v': v, 'i': i, 'f': fv, 'v_spec': av, 'i_spec': ai,
                       'v_filt': vf, 'i_filt': i_f}
    vb, ib = bin_average(np.concatenate(vs), np.concatenate(is_), rig.bin_width,
                         (rig.bin_range[0], rig.bin_range[1] + 2 * rig.voltage_bias))
    vb, shift = zero_shift(vb, ib)
    sel = (vb >= rig.bin_range[0]) & (vb <= rig.bin_range[1])
    return IdentificationResult(run, vb[sel], ib[sel], shift, fit_polynomial(vb[sel], ib[sel]),
                                example)


def project_kappa(trials: int | None = None, rig: RigConfig | None = None, truth=None
                  ) -> tuple[IdentificationResult, dict[str, IdentificationResult]]:
    """The project's kappa: the pipeline on EM.1-EM.3 with the smooth physical characteristic
    (:func:`diode_circuit.physical_diode.load_physical_diode`, default ``truth``) as the
    diode that generates the "measurements"; the run whose fit lies closest to the
    data-sheet points is chosen, as the thesis chose (B.4).

    Returns
    -------
    best, all_runs : IdentificationResult, dict
    """
    runs, rig0 = load_runs()
    h = load_physical_diode() if truth is None else truth
    results = {name: identify(h, run, rig or rig0, trials) for name, run in runs.items()}
    best = min(results.values(), key=lambda r: datasheet_error(r.polynomial))
    return best, results


def _main() -> None:   # pragma: no cover - regenerates data/diode_kappa.yaml
    best, results = project_kappa()
    _, rig = load_runs()
    h = load_physical_diode()
    doc = {'identified': {
        'kappa': [float(f'{k:.8g}') for k in best.polynomial.kappa],
        'units': 'A/V, A/V^2, A/V^3, A/V^4, A/V^5',
        'run': best.run.name,
        'provenance': (
            'python -m diode_circuit.identification: the A.4 pipeline (identify) on the '
            'simulated rig of data/identification_runs.yaml, runs EM.1-EM.3, '
            f'{rig.trials} trials x {rig.periods} periods each, seed {rig.seed}; generating '
            'characteristic: the smooth physical diode of data/diode_physical.yaml '
            '(diode_circuit.physical_diode); the run closest to the data-sheet points '
            '(Table A.2) is kept. kappa are not printed in the thesis.'),
        'max_error_a': float(f'{best.max_error(h):.4g}'),
        'datasheet_rms_a': {k: float(f'{datasheet_error(r.polynomial):.4g}')
                            for k, r in results.items()},
        'zero_shift_v': float(f'{best.shift:.4g}'),
    }}
    print(yaml.safe_dump(doc, sort_keys=False, width=100))


if __name__ == '__main__':   # pragma: no cover
    _main()
