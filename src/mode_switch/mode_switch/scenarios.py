"""The closed-loop scenarios of Papers D and E as frozen specifications, and their runs.

``SCENARIOS`` maps a name to a :class:`ScenarioSpec`; the factories build the SAME plant,
controller and supervisor from a spec for the in-process loop (:func:`run_scenario`) and for
the ROS nodes (issue 7, parameter ``scenario``):

>>> spec = SCENARIOS['e41']
>>> sup = make_supervisor(spec)
>>> ctl = make_controller(spec, load_params(spec.params))
>>> plant = make_plant(spec, 'full_order', seed=0)

Scenarios (sources; values the thesis does not print are marked *chosen* and explained):

``paper-d-003``, ``paper-d-007`` (D.4, Table D.2)
    Paper D parameters and Table D.1 gains (no FF); ramp 0.03 / 0.07 m/s from x = 0 into the
    hard stop at 0.11 m, then a constant 3500 / 7000 N; relay (D.12), alpha/beta
    +-1500 N, xi = 2000 N. Run length: the nominal contact time (0.11 m / slope) plus the
    force phase whose sample count Table D.2 implies, ISE / MSE at 2 kHz
    (:data:`TABLE_D2_SAMPLES`): 1.25e9 / 178e3 = 7022 samples (3.51 s) at 3500 N,
    3.72e9 / 197e3 = 18883 (9.44 s) at 7000 N.
``e41`` (E.4.1, Figs. E.6-E.9)
    Paper E parameters, Table E.2 gains with FF; ramp 0.03 m/s to the hard stop, 3500 N held,
    then a slow half cosine to zero, switch back at F_L <= 500 N (F_H <= beta), -0.03 m/s
    ramp home. *Chosen*: hold 2.0 s and fall 5.0 s after the switch, so that the switch
    back (with the noise below: when the true force is near 1500 N) falls at about 8.5 s,
    where Fig. E.6 zooms on it; end at 13 s, about 0.8 s after the ramp reaches 0.
``e42`` (E.4.2, Figs. E.10-E.13)
    Paper E parameters and gains; antagonist environment (left cylinder, PRV pulsed 10 s /
    60 %, high from 4 s to 10 s, in the plant); ramp within 1.5 s, then a slow sinusoid;
    force steps 3375 -> 4500 -> 3150 N; the position reference is recomputed on the fly after
    switching back. *Chosen*: ramp to 0.05 m, sinusoid amplitude 0.02 m and period 6 s; force
    steps at 0, 2.0 and 3.5 s after the switch; end at 14 s (before the next PRV pulse).
    Experiment settings of the antagonist (E.4.2 and Appendix F describe them, print no
    values): the BDCV is driven open loop at a fixed feed-forward opening that "continuously
    drives" the left cylinder against the right one, the PRV before it is pulsed. *Chosen*:
    PRV high 27.8 bar (3.6 kN on A_C: above the 3.5 kN switching level and between the force
    references, so the rod retracts at 3375 / 3150 N and extends at 4500 N, E.4.2's
    relative motion while the force is held; 27.8 rather than 27.5 bar centres the net
    excursion, which is retracting); BDCV opening 0.14 of the assumed full K_bdcv (1.4e-7
    m^3/(s sqrt(Pa))): the force-phase speed of the rod is proportional to it; 0.14 is the
    smallest opening with which the antagonist yields fast enough at 10 s (with the 10 ms PRV
    lag of the parameter set) for the load force to drop below the release threshold in
    every seed tried (0.12: 2 of 4 seeds, 0.08: 1 of 10), and it keeps the rod off both
    stroke ends (x 5-103 mm over the force phase, 4 seeds; 0.2 and more reach them). With
    the old fully open BDCV (K_bdcv 1e-6) the rod ran into both stroke ends and F_L spiked
    to 9.8 kN. PRV low level 0.5 bar (65 N on A_C): the release at 10 s needs the load force
    (left pressure force plus left friction, ~90 N) well below the 500 N release threshold;
    at 2 bar (260 N) seed 7 of 20 missed it and the rod ran into the 110 mm stop in force
    control (F_L 6.3 kN); at 0.5 bar 40 of 40 seeds switch once each way (4.026-4.036 s,
    10.01-10.06 s) with the rod at 2.8-104.6 mm in the force phase. (A 5 ms PRV lag instead
    also rescues seed 7, but is faster than such valves settle.) All these values are in the
    ``paper_e`` parameter set (only E.4.2 uses its antagonist), so the ROS graph and the
    in-process loop run the same plant.

All use force-sensor noise on 16-bit channels (``SensorConfig.rig``) and the 100 Hz LPF. The
noise level is derived, not printed: D.3.4 reports peaks "of up to 1500 N in either
direction"; the largest of the ~2e4 samples of a run of Gaussian noise is about 4.3 standard
deviations, so std = 1500 / 4.3 = 350 N. (Table D.2's force MSE of 178e3 N^2, i.e. an RMS of
422 N including the contact transient, bounds it from above.) With std = 500 N (+-3 std =
1500 N) the peaks reach ~2200 N and the hysteresis band of 3000 N is crossed by noise alone
in some runs: 2 of 20 E.4.1 seeds then fail to switch exactly once each way (seed 9
switches twice each way).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

from pwa_controller.compensator import DeadZoneCompensator
from pwa_controller.controller import HybridController
from pwa_controller.gains import GAIN_PRESETS
from pwa_controller.loop import LoopResult, run_loop
from pwa_controller.lpf import SecondOrderLowPass
from pwa_plant.hydraulics.sensors import FORCE_NOISE_STD

from .indicators import indicators
from .references import ForceHold, ForceSteps, HoldThenCosine, Ramp, RampThenSine
from .relays import DelayedRelay, HysteresisRelay, Relay
from .supervisor import Supervisor

__all__ = ['PASSIVE_ANTAGONIST', 'SCENARIOS', 'TABLE_D2_SAMPLES', 'ScenarioSpec', 'RelaySpec',
           'RampSpec', 'RampSineSpec', 'ForceHoldSpec', 'HoldCosineSpec', 'ForceStepsSpec',
           'ScenarioResult',
           'make_supervisor', 'make_controller', 'make_plant', 'run_scenario', 'get_spec',
           'scenario_params', 'make_sensors']

DT = 5e-4  # s; equals pwa_plant.hydraulics.DT (checked in the tests)

# E.4.1's passive antagonist, in process only: "the BDCV is in zero position, thus opening both
# cylinder chamber lines to the tank and providing no active counteraction force but passive
# additional load only". The 'antagonist' environment feeds the left cap chamber from the PRV
# through the BDCV and drains the rod chamber to tank; with the PRV at tank pressure (0 / 1 Pa:
# the parameter check wants prv_low < prv_high; 1 Pa on A_C is 1 mN) both lines go to
# tank, and the BDCV fully open (opening 1 of the assumed K_bdcv: the zero position's A/B -> T
# passages, not printed). The dragged left cylinder then adds its friction, its inertia and
# the throttling through the BDCV to F_L. The ROS graph cannot run it: the plant node takes
# only a parameter set name (paper_c/d/e) and an environment, and paper_e's PRV/BDCV values
# are E.4.2's (docs/misprints.md, "E.4.1 environment"); so e41 keeps the hard stop and
# fig-e8-e9 reports this variant beside it.
PASSIVE_ANTAGONIST: tuple[tuple[str, float], ...] = (
    ('bdcv_opening', 1.0), ('prv_low', 0.0), ('prv_high', 1.0))


@dataclass(frozen=True)
class RelaySpec:
    """Switching function of a scenario (Chapter 3.4).

    ``kind``: ``'hysteresis'`` (E.24), ``'relay'`` (3.3, switches at ``F_H >= threshold``),
    ``'delayed'`` (Fig. 3.4, ``delay_samples`` samples). All act on ``F_H = F_L - offset``.
    """

    kind: str = 'hysteresis'
    alpha: float = 1500.0        # N, (E.24)
    beta: float = -1500.0        # N, (E.24)
    offset: float = 2000.0       # N, xi of (E.24)
    threshold: float = 0.0       # N, plain and delayed relay level of F_H
    delay_samples: int = 40      # samples (20 ms at 2 kHz), delayed relay; chosen

    def __post_init__(self) -> None:
        if self.kind not in ('hysteresis', 'relay', 'delayed'):
            raise ValueError(f"RelaySpec: kind must be 'hysteresis', 'relay' or 'delayed', "
                             f'got {self.kind!r}')
        self.build()  # validates the thresholds now, not when the loop first runs

    def build(self):
        if self.kind == 'hysteresis':
            return HysteresisRelay(self.alpha, self.beta, self.offset)
        if self.kind == 'relay':
            return Relay(self.threshold, self.offset)
        return DelayedRelay(self.delay_samples, self.threshold, self.offset)


@dataclass(frozen=True)
class RampSpec:
    """:class:`~mode_switch.references.Ramp` [m/s, m]."""

    slope: float
    return_slope: float | None = None
    home: float = 0.0

    def __post_init__(self) -> None:
        self.build()

    def build(self) -> Ramp:
        return Ramp(self.slope, return_slope=self.return_slope, home=self.home)


@dataclass(frozen=True)
class RampSineSpec:
    """:class:`~mode_switch.references.RampThenSine` [m, s]."""

    x1: float
    t_ramp: float
    amplitude: float
    period: float
    blend: float = 2.0

    def __post_init__(self) -> None:
        self.build()

    def build(self) -> RampThenSine:
        return RampThenSine(self.x1, self.t_ramp, self.amplitude, self.period, self.blend)


@dataclass(frozen=True)
class ForceHoldSpec:
    level: float  # N

    def __post_init__(self) -> None:
        self.build()

    def build(self) -> ForceHold:
        return ForceHold(self.level)


@dataclass(frozen=True)
class HoldCosineSpec:
    level: float  # N
    hold: float   # s
    fall: float   # s

    def __post_init__(self) -> None:
        self.build()

    def build(self) -> HoldThenCosine:
        return HoldThenCosine(self.level, self.hold, self.fall)


@dataclass(frozen=True)
class ForceStepsSpec:
    times: tuple[float, ...]   # s after the first switch to force
    levels: tuple[float, ...]  # N

    def __post_init__(self) -> None:
        self.build()

    def build(self) -> ForceSteps:
        return ForceSteps(self.times, self.levels)


@dataclass(frozen=True)
class ScenarioSpec:
    """Everything that defines one closed-loop scenario.

    Attributes
    ----------
    name, source, description : str
    params : str
        Parameter set of ``pwa_plant.hydraulics.load_params``.
    environment : str
        ``'hard_stop'`` or ``'antagonist'`` (plant environments).
    gains : str
        Key of ``pwa_controller.gains.GAIN_PRESETS``.
    feed_forward : bool or None
        ``None`` keeps the preset's FF; ``False`` removes it, ``True`` sets FF = K1 / K4.
    param_overrides : tuple of (name, value)
        Experiment settings that replace values of the parameter set (``load_params``
        keywords), e.g. the PRV level of E.4.2.
    relay : RelaySpec
    position : RampSpec or RampSineSpec
    force : ForceHoldSpec, HoldCosineSpec or ForceStepsSpec
    t_end : float
        Run length [s].
    force_noise : float
        Standard deviation of the force-sensor noise [N] (350, from D.3.4); 0 and
        ``other_noise`` empty with ``sensors=False`` gives ideal sensors.
    other_noise : tuple of (field, std)
        Further channel noise for ``SensorConfig.rig``.
    sensors : bool
        False: ideal sensors (no quantisation, no noise).
    lpf_cutoff_hz : float
        Low-pass cut-off (D.3.3, E.3.3: 100 Hz).
    u_max : float
        Valve command saturation.
    seed : int
        Default noise seed.
    """

    name: str
    source: str
    params: str
    environment: str
    gains: str
    relay: RelaySpec
    position: RampSpec | RampSineSpec
    force: ForceHoldSpec | HoldCosineSpec | ForceStepsSpec
    t_end: float
    feed_forward: bool | None = None
    param_overrides: tuple[tuple[str, float], ...] = ()
    force_noise: float = FORCE_NOISE_STD  # N, 350, derived from D.3.4 (module docstring)
    other_noise: tuple[tuple[str, float], ...] = ()
    sensors: bool = True
    lpf_cutoff_hz: float = 100.0
    u_max: float = 1.0
    seed: int = 0
    description: str = ''

    def __post_init__(self) -> None:
        if self.gains not in GAIN_PRESETS:
            raise ValueError(f'ScenarioSpec {self.name!r}: unknown gain preset {self.gains!r}; '
                             f'known: {sorted(GAIN_PRESETS)}')
        if self.environment not in ('hard_stop', 'antagonist', 'free'):
            raise ValueError(f'ScenarioSpec {self.name!r}: unknown environment '
                             f'{self.environment!r}')
        if not self.t_end > 0:
            raise ValueError(f'ScenarioSpec {self.name!r}: t_end must be > 0, got {self.t_end}')
        if not self.force_noise >= 0:
            raise ValueError(f'ScenarioSpec {self.name!r}: force_noise must be >= 0, '
                             f'got {self.force_noise}')
        SecondOrderLowPass(self.lpf_cutoff_hz, 1.0 / DT)  # refuses a cut-off >= Nyquist
        if not self.u_max > 0:
            raise ValueError(f'ScenarioSpec {self.name!r}: u_max must be > 0, got {self.u_max}')

    def replace(self, **changes) -> ScenarioSpec:
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)

    def gain_set(self):
        g = GAIN_PRESETS[self.gains]
        if self.feed_forward is None:
            return g
        return g.with_paper_e_feed_forward() if self.feed_forward else g.without_feed_forward()


_HYST = RelaySpec()

#: Samples per phase implied by Table D.2 (ISE as a sample sum over MSE):
#: ``(position, force)`` for 0.03 m/s / 3500 N and 0.07 m/s / 7000 N.
TABLE_D2_SAMPLES = {'003': (round(0.012 / 5.65e-7), round(1.25e9 / 178e3)),
                    '007': (round(0.0237 / 2.65e-6), round(3.72e9 / 197e3))}


def _paper_d_t_end(slope: float, tag: str) -> float:
    """Nominal contact (x_s = 0.11 m, D.4) plus the Table D.2 force phase at 2 kHz [s]."""
    return round(0.11 / slope + TABLE_D2_SAMPLES[tag][1] * DT, 3)


SCENARIOS: dict[str, ScenarioSpec] = {
    'paper-d-003': ScenarioSpec(
        name='paper-d-003', source='Paper D, D.4, Figs. D.6-D.7, Table D.2',
        params='paper_d', environment='hard_stop', gains='paper_d', relay=_HYST,
        position=RampSpec(0.03), force=ForceHoldSpec(3500.0),
        t_end=_paper_d_t_end(0.03, '003'),
        description='0.03 m/s ramp into the hard stop, then 3500 N (Table D.1 gains, no FF)'),
    'paper-d-007': ScenarioSpec(
        name='paper-d-007', source='Paper D, D.4, Figs. D.8-D.10, Table D.2',
        params='paper_d', environment='hard_stop', gains='paper_d', relay=_HYST,
        position=RampSpec(0.07), force=ForceHoldSpec(7000.0),
        t_end=_paper_d_t_end(0.07, '007'),
        description='0.07 m/s ramp into the hard stop, then 7000 N (Table D.1 gains, no FF)'),
    'e41': ScenarioSpec(
        name='e41', source='Paper E, E.4.1, Figs. E.6-E.9',
        params='paper_e', environment='hard_stop', gains='paper_e', relay=_HYST,
        position=RampSpec(0.03, return_slope=-0.03, home=0.0),
        force=HoldCosineSpec(3500.0, hold=2.0, fall=5.0), t_end=13.0,
        description='0.03 m/s to the hard stop, 3500 N, cosine down, switch back, ramp home'),
    'e42': ScenarioSpec(
        name='e42', source='Paper E, E.4.2, Figs. E.10-E.13',
        params='paper_e', environment='antagonist', gains='paper_e', relay=_HYST,
        position=RampSineSpec(x1=0.05, t_ramp=1.5, amplitude=0.02, period=6.0),
        force=ForceStepsSpec((0.0, 2.0, 3.5), (3375.0, 4500.0, 3150.0)), t_end=14.0,
        description='dynamic environment: antagonist cylinder, PRV pulse 4-10 s, force steps'),
}


def get_spec(name_or_spec: str | ScenarioSpec) -> ScenarioSpec:
    """The spec of a scenario name (or the spec itself)."""
    if isinstance(name_or_spec, ScenarioSpec):
        return name_or_spec
    try:
        return SCENARIOS[name_or_spec]
    except KeyError:
        raise ValueError(f'unknown scenario {name_or_spec!r}; known: {sorted(SCENARIOS)}') \
            from None


def scenario_params(spec: ScenarioSpec | str):
    """``load_params(spec.params, **spec.param_overrides)``."""
    spec = get_spec(spec)
    from pwa_plant.hydraulics import load_params
    return load_params(spec.params, **dict(spec.param_overrides))


def make_supervisor(spec: ScenarioSpec | str) -> Supervisor:
    """A fresh supervisor (relay + reference plans) for ``spec``."""
    spec = get_spec(spec)
    return Supervisor(spec.relay.build(), spec.position.build(), spec.force.build())


def make_controller(spec: ScenarioSpec | str, params=None) -> HybridController:
    """A fresh controller: the spec's gains, the compensator of ``params.deadzone``, the LPF."""
    spec = get_spec(spec)
    if params is None:
        params = scenario_params(spec)
    return HybridController(spec.gain_set(), DeadZoneCompensator(params.deadzone),
                            SecondOrderLowPass(spec.lpf_cutoff_hz, 1.0 / DT), u_max=spec.u_max)


def make_sensors(spec: ScenarioSpec | str):
    """``SensorConfig`` of the spec (``None`` = ideal sensors)."""
    spec = get_spec(spec)
    if not spec.sensors:
        return None
    from pwa_plant.hydraulics import SensorConfig
    return SensorConfig.rig(force_noise=spec.force_noise, **dict(spec.other_noise))


def make_plant(spec: ScenarioSpec | str, model: str = 'full_order', seed: int | None = None,
               params=None):
    """A fresh ``HydraulicPlant`` in the spec's environment, with its sensors."""
    spec = get_spec(spec)
    from pwa_plant.hydraulics import HydraulicPlant
    if params is None:
        params = scenario_params(spec)
    return HydraulicPlant(params, model=model, environment=spec.environment,
                          sensors=make_sensors(spec),
                          seed=spec.seed if seed is None else int(seed))


@dataclass
class ScenarioResult:
    """One run: the spec, the time series and the (D.17) indicators.

    ``indicators`` are computed from the measured (noisy) signals, as the thesis and the bag
    analysis do; ``indicators_true`` from the noise-free outputs (same mode and reference
    series), e.g. for the true force overshoot at contact.
    """

    spec: ScenarioSpec
    model: str
    seed: int
    loop: LoopResult
    indicators: dict = field(default_factory=dict)
    indicators_true: dict = field(default_factory=dict)


def run_scenario(name: str | ScenarioSpec, model: str = 'full_order', seed: int | None = None,
                 t_end: float | None = None, progress: Callable[[float], None] | None = None,
                 record_true: bool = True, **changes) -> ScenarioResult:
    """Run a scenario in one process and compute its indicators.

    Parameters
    ----------
    name : str or ScenarioSpec
        Key of :data:`SCENARIOS` or a spec.
    model : str
        Plant model (``'full_order'``, ``'pwa'``... as ``HydraulicPlant`` takes them).
    seed : int, optional
        Noise seed (default: the spec's).
    t_end : float, optional
        Shorter (or longer) run than the spec's.
    progress : callable, optional
        Passed to :func:`~pwa_controller.loop.run_loop`.
    **changes
        Spec fields to replace, e.g. ``relay=RelaySpec('relay')``, ``feed_forward=False``.
    """
    spec = get_spec(name)
    if changes:
        spec = spec.replace(**changes)
    params = scenario_params(spec)
    seed = spec.seed if seed is None else int(seed)
    plant = make_plant(spec, model, seed, params=params)
    ctl = make_controller(spec, params)
    sup = make_supervisor(spec)
    res = run_loop(plant, ctl, sup, spec.t_end if t_end is None else t_end, dt=DT,
                   record_true=record_true, progress=progress)
    ind = indicators(res.t, res.mode, res.ref, res['x'], res['f_l'])
    ind_true = indicators(res.t, res.mode, res.ref, res.true('x'), res.true('f_l')) \
        if record_true else {}
    return ScenarioResult(spec=spec, model=model, seed=seed, loop=res, indicators=ind,
                          indicators_true=ind_true)
