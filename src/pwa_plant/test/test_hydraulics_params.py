"""Parameter sets: the thesis' numbers, their sources, and refusal of nonsense."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from pwa_plant.hydraulics import DT, DeadZone, HydraulicParams, load_params
from pwa_plant.hydraulics.params import PARAM_SETS


@pytest.mark.parametrize('name', PARAM_SETS)
def test_every_value_has_a_source(name):
    p = load_params(name)
    assert isinstance(p, HydraulicParams)
    fields = {f.name for f in dataclasses.fields(p)} - {'name', 'sources', 'deadzone',
                                                          'stribeck'}
    for f in fields:
        assert f in p.sources and p.sources[f].strip(), f
    assert all(k in p.sources for k in ('deadzone_beta', 'stribeck_f_c'))


def test_thesis_numbers():
    c, e = load_params('paper_c'), load_params('paper_e')
    assert DT == 5e-4
    assert c.m == 1.394 and e.m == 1.7026                     # Table C.3, E.3.5
    assert c.K == 0.252e-6 and e.K == 0.25e-6
    assert e.A_bar == 1e-3
    assert c.A_bar == pytest.approx(0.5 * (c.A_A + c.A_B))   # (C.14)
    assert e.V_t == pytest.approx(1.4e-3)
    assert e.c_stop == 1.2e8 and e.x_s == 0.11
    # (D.14): E_s A_s / L0 rounds to the printed 1.2e8
    assert 210e9 * 5e-4 / 0.88 == pytest.approx(e.c_stop, rel=0.01)
    assert e.omega0(0.10) == 816.8 and e.omega0(0.25) == 628.3 and e.omega0(0.9) == 220.0
    assert e.omega0(0.5) == pytest.approx(628.3 + (0.25 / 0.65) * (220 - 628.3))
    assert (e.omega_position, e.k_s_position, e.d_s_position) == (2.23e3, 1.0151e3, 30.755)
    assert (e.omega_force, e.k_s_force, e.d_s_force) == (2.0125e3, 6.2499e3, 0.0)


def test_deadzone_table_c4_fixed_and_continuous():
    dz = load_params('paper_e').deadzone
    lin = dz.linearised
    assert lin.slopes == (0.0, 1.0, 0.04, 1.0, 0.0)           # Table C.4 as printed
    assert lin.offsets == (-1.0, 0.1, 0.0, -0.1, 1.0)
    np.testing.assert_allclose(lin.breaks, (-1.1, -0.1 / 0.96, 0.1 / 0.96, 1.1), rtol=1e-12)
    assert lin.max_jump()[0] < 1e-12
    # the printed breaks at +-0.1 would jump by k_creep * beta = 0.004
    assert 0.04 * 0.1 - 0.0 == pytest.approx(0.004)
    u = np.linspace(-1.5, 1.5, 3001)
    np.testing.assert_allclose([dz(v) for v in u], lin(u), atol=1e-15)
    assert dz(0.05) == pytest.approx(0.002) and dz(0.5) == pytest.approx(0.4)
    assert dz(1.3) == 1.0 and dz(-1.3) == -1.0


def test_stribeck_linearisation_fixed():
    p = load_params('paper_e')
    lin = p.stribeck_linearised
    np.testing.assert_allclose(lin.breaks, (-0.05438, -0.01453, -0.006623, 0.006623,
                                            0.01456, 0.05426), atol=2e-5)
    assert lin(0.006623) == pytest.approx(121.4, abs=0.5)
    assert lin.max_jump()[0] < 1e-9


def _write(tmp_path, **changes):
    src = yaml.safe_load(open(load_params.__globals__['resources'].files('pwa_plant')
                              / 'data' / 'hydraulics_paper_e.yaml'))
    for key, value in changes.items():
        if value is None:
            del src['parameters'][key]
        else:
            src['parameters'][key]['value'] = value
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(src))
    return path


@pytest.mark.parametrize('key,value,match', [
    ('m', -1.0, 'm must be'),
    ('V_A', 0.0, 'V_A must be'),
    ('P_T', 2e7, 'P_T'),
    ('x_s', 0.3, 'x_s'),
    ('valve_openings', [0.25, 0.1, 0.9], 'valve_openings out of order'),
    ('deadzone_beta', 1.5, 'beta'),
    ('deadzone_k_creep', -0.1, 'k_creep'),
    ('stribeck_f_s', 10.0, 'f_s'),
    ('stribeck_k_w', [1105.0, -0.254, -3867.0, 1.833e3, -3867.0, -0.819, 1105.0],
     'negative width'),
    ('prv_low', 5e6, 'prv_low'),
    ('A_B', 2e-3, 'A_B'),
    ('E', 'lots', "'E' must be numeric"),
    ('K', None, 'missing parameter'),
])
def test_bad_parameters_are_refused_by_name(tmp_path, key, value, match):
    path = _write(tmp_path, **{key: value})
    with pytest.raises(ValueError, match=match):
        load_params(path)


def test_unknown_and_unsourced_parameters(tmp_path):
    path = _write(tmp_path)
    doc = yaml.safe_load(path.read_text())
    doc['parameters']['mass_typo'] = {'value': 1.0, 'source': 'x'}
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match='mass_typo'):
        load_params(path)
    del doc['parameters']['mass_typo']
    del doc['parameters']['m']['source']
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match="'m' has no"):
        load_params(path)
    with pytest.raises(ValueError, match='neither'):
        load_params('paper_z')


def test_overrides_and_replace_validate():
    p = load_params('paper_e', P_S=8.5e6)
    assert p.P_S == 8.5e6 and p.sources['P_S'] == 'override'
    with pytest.raises(ValueError, match='m must be'):
        p.replace(m=0.0)
    with pytest.raises(ValueError, match='alpha'):
        DeadZone(alpha=-1.0)
    assert math.isclose(p.hydraulic_frequency, math.sqrt(4e9 * 1e-6 / (1.4e-3 * 1.7026)))


def test_paper_e_position_linearisation_matches_the_fitted_friction():
    # E.3.5: Omega = sqrt(0.5 (P_S - P_L)) at the 0.03 m/s ramp; in steady motion the load
    # pressure only carries the friction, P_L = f(0.03) / A_bar, with the fitted (C.11)
    from pwa_plant.hydraulics import stribeck
    p = load_params('paper_e')
    p_l = float(stribeck(0.03, p.stribeck)) / p.A_bar
    assert 80e3 < p_l < 100e3
    assert math.sqrt(0.5 * (p.P_S - p_l)) == pytest.approx(p.omega_position, rel=0.005)
    # and the slope k_s of the position-mode line is the fitted viscous coefficient sigma
    assert p.stribeck.sigma == pytest.approx(p.k_s_position, rel=0.01)
