"""Integrator kernels of the rig models: closures over the parameters, scalar Python.

Each ``make_*`` returns ``substep(s, u, h[, w0]) -> list`` advancing the state list ``s`` by
``h`` seconds under valve command ``u``. Physics and integrator are described in
:mod:`pwa_plant.hydraulics.plant`.

How the kernels are built. The closed-loop studies call a substep 10^5-10^6 times per run
and a Python call costs about as much as a dozen float operations, so the hot kernels are
flat: no calls but the math functions, the parameters bound as closure constants. They are
*generated* from single definitions instead of being written out by hand:

- the pieces the models share are source templates, each defined once: the valve's
  dead-zone map is :data:`~pwa_plant.hydraulics.params.DEADZONE_SOURCE`, next to
  :class:`~pwa_plant.hydraulics.params.DeadZone` (whose ``__call__`` is compiled from the
  same text); the Stribeck friction (C.11) and its Jacobian slope are
  :data:`STRIBECK_SOURCE` and :data:`STRIBECK_SLOPE_SOURCE`; the Table C.5 friction
  (:attr:`HydraulicParams.stribeck_linearised`) and its slope are
  :data:`PWA_FRICTION_SOURCE` and :data:`PWA_SLOPE_SOURCE` over a cell lookup generated
  from the breaks (:func:`_cell_source`, also for the ``C_q`` cells); the contact forces,
  the antagonist's chambers and each family's right-hand side (:data:`FULL_ORDER_RHS_SOURCE`,
  :data:`REDUCED_RHS_SOURCE`, used by both stages) likewise;
- one template per model family writes the stages out: :data:`FULL_ORDER_TEMPLATE` (free,
  hard stop, antagonist), :data:`REDUCED_TEMPLATE` (reduced or PWA model; free, hard stop,
  antagonist) and :data:`PWA_PLANT_STEP_TEMPLATE` (the PWA ``plant.step`` with the
  trapezoid stage fused in). A line ``%name args`` is where a shared piece goes; ``%if``
  / ``%elif`` / ``%else`` / ``%end`` lines and ``[[flag: text]]`` keep what one
  configuration adds (:func:`expand`);
- :func:`_generate` expands a template for one configuration and compiles it once (cached:
  a second plant, or a rebuild by ``set_supply_pressure``, only binds new constants) into a
  factory, and calls that with the constants. ``kernel.source`` is the generated text:
  read it to see what runs.

The expansion pastes text, so the kernels compute what the hand-written ones before them did,
expression for expression: ``test/test_kernels_golden.py`` holds every model's trajectories
bit for bit against those (reference written at commit e74e07c) and
``test_hydraulics_kernels`` checks the expansion and that no kernel has a dead-zone or
friction of its own. The generic kernels :func:`make_full_order`, :func:`make_reduced` and
:func:`make_pwa` (``rhs``/``solve`` functions, readable, slower; ``make_pwa`` also runs the
``include_cqp`` / ``signed=False`` flows) are the independent cross-check
(``test_hydraulics_models``); they call :meth:`DeadZone.__call__`, :func:`make_friction`
and :func:`make_pwa_friction`, the same definitions.

The valve (C.3) is linear with ``u`` and ``omega0`` held over a step, so its two states are
advanced exactly (:func:`valve_exact`); the Rosenbrock stages still carry them to evaluate
the opening inside the step.

Jacobian choices (the W of the Rosenbrock-W method; any W keeps ROS2 second order, the
stiff parts must be in it for stability): the contact springs enter when the rod is within
``2 h |x_dot|`` of a stop (so a stage that enters contact is already treated implicitly), and
the friction slope is that of :func:`make_jslope`: its maximum (at zero velocity) when the
velocity is predicted to reverse within the step, else the steeper end of the step.
"""

from __future__ import annotations

import math
import re
import textwrap

from .params import DeadZone, HydraulicParams

__all__ = ['valve_exact', 'make_jslope', 'make_pwa_jslope', 'make_friction', 'make_pwa_friction',
           'make_full_order', 'make_full_order_fast', 'make_full_order_antagonist_fast',
           'make_reduced', 'make_reduced_fast', 'make_reduced_antagonist_fast', 'make_pwa',
           'make_pwa_fast', 'make_pwa_plant_step', 'checked_command', 'expand', 'GAMMA',
           'STRIBECK_SOURCE', 'STRIBECK_SLOPE_SOURCE', 'PWA_FRICTION_SOURCE', 'PWA_SLOPE_SOURCE']

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)   # ROS2 (Verwer et al. 1999)

# ----------------------------------------------------------------- the shared definitions
#: Stribeck friction (C.11) at velocity ``{v}``: ``f = f_cs + f_visc`` with the
#: Coulomb/Stribeck part ``f_cs`` and the viscous part ``f_visc``, kept apart since the
#: kernels' force sums subtract them one by one. Leaves ``a = |v / chi|``, ``th``, ``ad``,
#: ``ee`` for :data:`STRIBECK_SLOPE_SOURCE`. Constants: the names of :func:`_stribeck_constants`.
STRIBECK_TERMS_SOURCE = """\
a = {v} * inv_chi
if a < 0.0:
    a = -a
th = tanh(gamma * {v})
ad = a ** delta
ee = exp(-ad)
"""
STRIBECK_SOURCE = STRIBECK_TERMS_SOURCE + """\
f_cs = th * (fc + dfs * ee)
f_visc = sigma * {v}
"""

#: The friction slope ``sl`` for the Jacobian (:func:`make_jslope`) at velocity ``{v}``
#: heading to ``{vp}``, after :data:`STRIBECK_TERMS_SOURCE` at ``{v}`` (its terms are reused
#: when the slope is taken at ``v`` itself).
STRIBECK_SLOPE_SOURCE = """\
if {v} * {vp} <= 0.0:
    sl = slope0
else:
    w = ({v} if {v} < {vp} else {vp}) if {v} > 0.0 else ({v} if {v} > {vp} else {vp})
    if w != {v}:
        %stribeck_terms w
    if a == 0.0:
        sl = slope0
    else:
        sl = (gamma * (1.0 - th * th) * (fc + dfs * ee) - th * dfs * ee * delta * ad / w
              + sigma)
"""

#: Table C.5 friction at ``{v}``: the cell ``{j}`` (:func:`_cell_source`, breaks ``wb<i>``)
#: and the terms ``f = f_k + f_d`` of its line (slopes ``wk``, offsets ``wd``).
PWA_FRICTION_SOURCE = """\
%cell {v} {j} wb
f_k = wk[{j}] * {v}
f_d = wd[{j}]
"""

#: :func:`make_pwa_jslope` as statements: the slope ``sl`` of the steepest cell on a
#: reversal, else the steeper of the cells of ``{v}`` (cell ``{j}``) and ``{vp}``.
PWA_SLOPE_SOURCE = """\
if {v} * {vp} <= 0.0:
    sl = k_max
elif lo_b[{j}] <= {vp} < hi_b[{j}]:
    sl = wk[{j}]
else:
    %cell {vp} j2 wb
    sl = wk[{j}] if wk[{j}] > wk[j2] else wk[j2]
"""


def _cell_source(v: str, i: str, prefix: str, n: int) -> str:
    """``i = 0 if v < b0 else 1 if v < b1 ... else n``: the cell of ``v`` among the ``n``
    increasing breaks bound as ``<prefix>0 ...`` (as ``PiecewiseAffine1D`` picks it)."""
    chain = ' else '.join(f'{k} if {v} < {prefix}{k}' for k in range(n))
    return f'{i} = ({chain} else {n})\n' if n else f'{i} = 0\n'


def _snippets(env: dict) -> dict:
    return {
        'deadzone': lambda nu, z, a='an': DeadZone.source(
            nu, z, a, beta='beta', alpha='alpha', k_creep='kcr', creep_break='cbr',
            saturation_break='sbr'),
        'stribeck_terms': lambda v: STRIBECK_TERMS_SOURCE.format(v=v),
        'stribeck': lambda v: STRIBECK_SOURCE.format(v=v),
        'stribeck_slope': lambda v, vp: STRIBECK_SLOPE_SOURCE.format(v=v, vp=vp),
        'pwa_friction': lambda v, j: PWA_FRICTION_SOURCE.format(v=v, j=j),
        'pwa_slope': lambda v, vp, j: PWA_SLOPE_SOURCE.format(v=v, vp=vp, j=j),
        'cell': lambda v, i, prefix: _cell_source(v, i, prefix, env[f'n_{prefix}']),
        'contact_force': lambda x: CONTACT_FORCE_SOURCE.format(x=x),
        'contact_jacobian': lambda: CONTACT_JACOBIAN_SOURCE,
        'antagonist': lambda x, v, p_c, p_d, f_c, f_d: ANTAGONIST_SOURCE.format(
            x=x, v=v, p_c=p_c, p_d=p_d, f_c=f_c, f_d=f_d),
        'antagonist_jacobian': lambda: ANTAGONIST_JACOBIAN_SOURCE,
        'full_order_rhs': lambda s='': FULL_ORDER_RHS_SOURCE.format(s=s),
        'reduced_rhs': lambda s='': REDUCED_RHS_SOURCE.format(s=s),
    }


_INLINE = re.compile(r'\[\[(!?)(\w+): ([^\]]*)\]\]')


def expand(template: str, env: dict) -> str:
    """The source of ``template`` for one configuration.

    ``env`` maps flag names to bools and ``n_<prefix>`` to break counts
    (:func:`_cell_source`). Lines ``%if flag`` (``%if !flag``) / ``%elif flag`` / ``%else``
    / ``%end`` keep or drop the lines between them; ``[[flag: text]]`` (``[[!flag: text]]``)
    inside a line is ``text`` (the one space after the colon dropped) when the flag is set
    (not set); a line ``%name args`` is replaced by the shared piece ``name``
    (:data:`STRIBECK_SOURCE`, ``DEADZONE_SOURCE``, ...) at that line's indentation.
    """
    snippets = _snippets(env)
    out: list[str] = []
    frames = [[True, True, True]]       # [parent active, a branch taken, active] per %if
    for line in template.splitlines():
        body = line.strip()
        if body.startswith('%'):
            word, *args = body[1:].split()
            top = frames[-1]
            if word in ('if', 'elif'):
                flag = args[0]
                on = not env[flag[1:]] if flag.startswith('!') else bool(env[flag])
                if word == 'if':
                    frames.append([top[2], on, top[2] and on])
                else:
                    top[2] = top[0] and not top[1] and on
                    top[1] = top[1] or on
            elif word == 'else':
                top[2] = top[0] and not top[1]
                top[1] = True
            elif word == 'end':
                frames.pop()
            elif top[2]:
                indent = line[:len(line) - len(line.lstrip())]
                piece = expand(snippets[word](*args), env)
                out += [indent + p for p in piece.splitlines()]
            continue
        if frames[-1][2]:
            out.append(_INLINE.sub(lambda m: m.group(3) if bool(env[m.group(2)]) != bool(
                m.group(1)) else '', line))
    if len(frames) != 1:
        raise ValueError('expand: unbalanced %if/%end')
    return '\n'.join(out) + '\n'


_FACTORIES: dict = {}


def _generate(template: str, env: dict, consts: dict, name: str = 'substep'):
    """Expand ``template`` for ``env``, compile it into a factory of the closure ``name`` over
    ``consts`` and return that closure (``.source`` attached). Expansion and compilation
    happen once per (template, configuration): a rebuild (``set_supply_pressure``) only
    binds new constants."""
    names = tuple(sorted(consts))
    key = (template, tuple(sorted(env.items())), names, name)
    hit = _FACTORIES.get(key)
    if hit is None:
        src = expand(template, env)
        text = (f'def _factory({", ".join(names)}):\n' + textwrap.indent(src, '    ')
                + f'    return {name}\n')
        ns: dict = {}
        exec(compile(text, f'<kernels.{name}>', 'exec'), ns)    # noqa: S102 (our templates)
        hit = _FACTORIES[key] = (ns['_factory'], src)
    factory, src = hit
    fn = factory(**consts)
    fn.source = src
    return fn


_MATH = {'sqrt': math.sqrt, 'tanh': math.tanh, 'exp': math.exp}


def checked_command(u: float, dt: float) -> float:
    """``float(u)`` if the valve command ``u`` and the period ``dt`` may be applied, else
    ``ValueError`` naming them: ``u`` in [-1, 1] (a normalised opening; 1e-9 of rounding
    allowed, NaN refused), ``0 < dt < 1e3`` s. Every ``HydraulicPlant.step`` (the method
    and each fast closure) calls this one check."""
    u = float(u)
    if not -1.000000001 <= u <= 1.000000001:      # also refuses NaN
        raise ValueError(f'HydraulicPlant.step: u must be finite and in [-1, 1], got {u}')
    if not 0.0 < dt < 1e3:
        raise ValueError(f'HydraulicPlant.step: dt must be > 0, got {dt}')
    return u


def _deadzone_constants(p: HydraulicParams) -> dict:
    dz = p.deadzone
    return {'beta': dz.beta, 'alpha': dz.alpha, 'kcr': dz.k_creep, 'cbr': dz.creep_break,
            'sbr': dz.saturation_break}


def _stribeck_constants(p: HydraulicParams) -> dict:
    fc, fs, sigma, chi, delta, gamma = p.stribeck.as_tuple()
    return {'fc': fc, 'dfs': fs - fc, 'sigma': sigma, 'inv_chi': 1.0 / chi, 'delta': delta,
            'gamma': gamma, 'slope0': gamma * fs + sigma, **_MATH}


def _pwa_friction_constants(p: HydraulicParams) -> tuple[dict, dict]:
    """The constants and the ``env`` entry of the Table C.5 pieces."""
    lin = p.stribeck_linearised
    wb, wk = lin.breaks, lin.slopes
    consts = {'wk': wk, 'wd': lin.offsets, 'k_max': max(wk), 'lo_b': (-math.inf, *wb),
              'hi_b': (*wb, math.inf), **{f'wb{i}': b for i, b in enumerate(wb)}}
    return consts, {'n_wb': len(wb)}


def _cq_constants(pwa_flow) -> tuple[dict, dict]:
    cb = pwa_flow.cq.breaks
    consts = {'ck': pwa_flow.cq.slopes, 'cd': pwa_flow.cq.offsets,
              **{f'cb{i}': b for i, b in enumerate(cb)}}
    return consts, {'n_cb': len(cb)}


def valve_exact(zeta: float):
    """Exact ZOH update of the valve (C.3) over ``h`` for constant ``u`` and ``omega0``.

    Returns ``step(nu, nu_dot, u, h, w0) -> (nu, nu_dot)`` (``zeta < 1``), or None for
    ``zeta >= 1`` (then the Rosenbrock stages integrate the valve too).
    """
    if not zeta < 1.0:
        return None
    root = math.sqrt(1.0 - zeta * zeta)
    exp, cos, sin = math.exp, math.cos, math.sin

    def step(nu, nud, u, h, w0):
        wd = w0 * root
        zw = zeta * w0
        e = exp(-zw * h)
        c = cos(wd * h)
        sn = sin(wd * h)
        y = nu - u
        return (u + e * ((c + zw / wd * sn) * y + sn / wd * nud),
                e * (-w0 * w0 * sn / wd * y + (c - zw / wd * sn) * nud))

    return step


def make_friction(p: HydraulicParams):
    """``f(v)`` of (C.11) as a fast scalar closure (from :data:`STRIBECK_SOURCE`)."""
    return _generate('def friction(v: float) -> float:\n    %stribeck v\n'
                     '    return f_cs + f_visc\n', {}, _stribeck_constants(p), 'friction')


def make_pwa_friction(p: HydraulicParams):
    """``f(v)`` of Table C.5 (:attr:`HydraulicParams.stribeck_linearised`) as a closure."""
    consts, env = _pwa_friction_constants(p)
    return _generate('def fric(v):\n    %pwa_friction v j\n    return f_k + f_d\n', env,
                     consts, 'fric')


def make_pwa_jslope(p: HydraulicParams):
    """The Table C.5 analogue of :func:`make_jslope`: the steepest cell on a reversal, else
    the steeper of the cells holding ``v`` and ``v_pred`` (:data:`PWA_SLOPE_SOURCE`)."""
    consts, env = _pwa_friction_constants(p)
    return _generate('def jslope(v, vp):\n    %cell v j wb\n    %pwa_slope v vp j\n'
                     '    return sl\n', env, consts, 'jslope')


def make_jslope(p: HydraulicParams):
    """The friction slope for the Jacobian: ``jslope(v, v_pred)``.

    ``v_pred = v + 2 h a`` is where the velocity heads within the step. If it changes sign
    (a reversal through the steep tanh region), the maximum slope ``gamma F_s + sigma``;
    otherwise the exact slope of (C.11) at the end nearer to zero velocity: the stiff tanh
    slope falls monotonically with |v|, so this bounds it along the step (elsewhere the slope
    stays below ~sigma, which is not stiff at these steps). :data:`STRIBECK_SLOPE_SOURCE`.
    """
    return _generate('def jslope(v, vp):\n    %stribeck_terms v\n    %stribeck_slope v vp\n'
                     '    return sl\n', {}, _stribeck_constants(p), 'jslope')
def make_full_order(p: HydraulicParams, environment: str, f_load: float = 0.0):
    """ROS2 substep of the full-order model (C.1)-(C.11) in ``environment``."""
    friction = make_friction(p)
    jslope = make_jslope(p)
    A_A, A_B, K, E = p.A_A, p.A_B, p.K, p.E
    V_A, V_B, C_L, P_S, P_T, L = p.V_A, p.V_B, p.C_L, p.P_S, p.P_T, p.stroke
    zeta = p.valve_zeta
    dz = p.deadzone
    reg2 = p.dp_reg ** 2
    stop = environment != 'free'
    ant = environment == 'antagonist'
    x_s, c_stop, c_end = p.x_s, p.c_stop, p.c_end
    mass = p.m + (p.m_left if ant else 0.0)
    inv_m = 1.0 / mass
    A_C, A_D, V_C, V_D = p.A_C, p.A_D, p.V_C, p.V_D
    K_b = p.K_bdcv * p.bdcv_opening   # the BDCV at its feed-forward opening (E.4.2)
    g0 = GAMMA
    sqrt = math.sqrt

    def rhs(s, u, w0, h, jac):
        nu = s[0]
        nud = s[1]
        p_a = s[2]
        p_b = s[3]
        x = s[4]
        v = s[5]
        z = dz(nu)      # dead-zone / saturation / creep, Table C.4
        if z > 0.0:
            da = P_S - p_a
            db = p_b - P_T
        else:
            da = p_a - P_T
            db = P_S - p_b
        qa2 = da * da + reg2
        qb2 = db * db + reg2
        ra = sqrt(sqrt(qa2))
        rb = sqrt(sqrt(qb2))
        zk = z * K
        c_a = E / (V_A + A_A * x)
        c_b = E / (V_B + A_B * (L - x))
        leak = C_L * (p_a - p_b)
        f_p_a = c_a * (zk * da / ra - A_A * v - leak)
        f_p_b = c_b * (-zk * db / rb + A_B * v + leak)
        force = p_a * A_A - p_b * A_B - friction(v) - f_load
        k_x = 0.0
        pen = x - x_s
        if stop:
            if pen > 0.0:
                force -= c_stop * pen
            if jac and pen + 2.0 * h * abs(v) > 0.0:
                k_x = c_stop
        if x < 0.0:
            force -= c_end * x
        elif x > L:
            force -= c_end * (x - L)
        if jac and (x < 2.0 * h * abs(v) or x > L - 2.0 * h * abs(v)):
            k_x += c_end
        if ant:
            p_c = s[6]
            p_d = s[7]
            p_prv = s[8]
            x_l = x_s - x
            dc = p_prv - p_c
            dd = p_d - P_T
            qc2 = dc * dc + reg2
            qd2 = dd * dd + reg2
            rc = sqrt(sqrt(qc2))
            rd = sqrt(sqrt(qd2))
            c_c = E / (V_C + A_C * x_l)
            c_d = E / (V_D + A_D * (L - x_l))
            f_p_c = c_c * (K_b * dc / rc + A_C * v)
            f_p_d = c_d * (-K_b * dd / rd - A_D * v)
            force -= p_c * A_C - p_d * A_D + friction(v)
        w2 = w0 * w0
        f = [nud, w2 * (u - nu) - 2.0 * zeta * w0 * nud, f_p_a, f_p_b, v, force * inv_m]
        if ant:
            f.append(f_p_c)
            f.append(f_p_d)
            f.append(0.0)
        if not jac:
            return f, None
        azk = zk if zk >= 0.0 else -zk
        j_aa = -c_a * (azk * (0.5 * da * da + reg2) / (qa2 * ra) + C_L)
        j_bb = -c_b * (azk * (0.5 * db * db + reg2) / (qb2 * rb) + C_L)
        j_vv = -jslope(v, v + 2.0 * h * force * inv_m) * inv_m
        jj = [j_aa, -c_a * A_A, j_bb, c_b * A_B, A_A * inv_m, -A_B * inv_m, -k_x * inv_m, j_vv]
        if ant:
            jj[7] = 2.0 * j_vv
            jj += [-c_c * K_b * (0.5 * dc * dc + reg2) / (qc2 * rc), c_c * A_C,
                   -c_d * K_b * (0.5 * dd * dd + reg2) / (qd2 * rd), -c_d * A_D,
                   -A_C * inv_m, A_D * inv_m]
        return f, jj

    def solve(j, r, g, w0, det, e1):
        # valve block [[1, -g], [g w0^2, 1 + 2 g zeta w0]]
        r0 = r[0]
        r1 = r[1]
        d0 = (e1 * r0 + g * r1) / det
        d1 = (r1 - g * w0 * w0 * r0) / det
        j_aa, j_av, j_bb, j_bv, j_va, j_vb, j_vx, j_vv = j[:8]
        da_ = 1.0 - g * j_aa
        db_ = 1.0 - g * j_bb
        lhs = 1.0 - g * j_vv - g * g * (j_va * j_av / da_ + j_vb * j_bv / db_ + j_vx)
        rhs_ = r[5] + g * (j_va * r[2] / da_ + j_vb * r[3] / db_ + j_vx * r[4])
        if ant:
            j_cc, j_cv, j_dd, j_dv, j_vc, j_vd = j[8:]
            dc_ = 1.0 - g * j_cc
            dd_ = 1.0 - g * j_dd
            lhs -= g * g * (j_vc * j_cv / dc_ + j_vd * j_dv / dd_)
            rhs_ += g * (j_vc * r[6] / dc_ + j_vd * r[7] / dd_)
            dv = rhs_ / lhs
            return [d0, d1, (r[2] + g * j_av * dv) / da_, (r[3] + g * j_bv * dv) / db_,
                    r[4] + g * dv, dv, (r[6] + g * j_cv * dv) / dc_,
                    (r[7] + g * j_dv * dv) / dd_, 0.0]
        dv = rhs_ / lhs
        return [d0, d1, (r[2] + g * j_av * dv) / da_, (r[3] + g * j_bv * dv) / db_,
                r[4] + g * dv, dv]

    vexact = valve_exact(zeta)

    def substep(s, u, h, w0):
        g = g0 * h
        e1 = 1.0 + 2.0 * g * zeta * w0
        det = e1 + g * g * w0 * w0
        f0, j = rhs(s, u, w0, h, True)
        k1 = solve(j, f0, g, w0, det, e1)
        s1 = [a + h * b for a, b in zip(s, k1)]
        f1, _ = rhs(s1, u, w0, h, False)
        k2 = solve(j, [a - 2.0 * b for a, b in zip(f1, k1)], g, w0, det, e1)
        out = [a + h * (1.5 * b + 0.5 * c) for a, b, c in zip(s, k1, k2)]
        if vexact is not None:
            out[0], out[1] = vexact(s[0], s[1], u, h, w0)
        return out

    return substep


def _reduced_core(p: HydraulicParams, environment: str, flow, dflow, fric, fslope,
                  f_load: float = 0.0):
    """The shared reduced/PWA mechanics; ``flow(z, p_l, jac)`` gives ``(Q_L, dQ_L/dP_L)``."""
    A, E, V_t, C_L, P_T, L = p.A_bar, p.E, p.V_t, p.C_L, p.P_T, p.stroke
    dz = p.deadzone
    reg2 = p.dp_reg ** 2
    stop = environment != 'free'
    ant = environment == 'antagonist'
    x_s, c_stop, c_end = p.x_s, p.c_stop, p.c_end
    mass = p.m + (p.m_left if ant else 0.0)
    inv_m = 1.0 / mass
    A_C, A_D, V_C, V_D = p.A_C, p.A_D, p.V_C, p.V_D
    K_b = p.K_bdcv * p.bdcv_opening   # the BDCV at its feed-forward opening (E.4.2)
    c4 = 4.0 * E / V_t
    sqrt = math.sqrt

    def rhs(s, z, h, jac):
        x = s[0]
        v = s[1]
        p_l = s[2]
        q = flow(z, p_l)
        f_p = c4 * (q - A * v - C_L * p_l)
        force = p_l * A - fric(v) - f_load
        k_x = 0.0
        pen = x - x_s
        if stop:
            if pen > 0.0:
                force -= c_stop * pen
            if jac and pen + 2.0 * h * abs(v) > 0.0:
                k_x = c_stop
        if x < 0.0:
            force -= c_end * x
        elif x > L:
            force -= c_end * (x - L)
        if jac and (x < 2.0 * h * abs(v) or x > L - 2.0 * h * abs(v)):
            k_x += c_end
        if ant:
            p_c = s[3]
            p_d = s[4]
            p_prv = s[5]
            x_l = x_s - x
            dc = p_prv - p_c
            dd = p_d - P_T
            qc2 = dc * dc + reg2
            qd2 = dd * dd + reg2
            rc = sqrt(sqrt(qc2))
            rd = sqrt(sqrt(qd2))
            c_c = E / (V_C + A_C * x_l)
            c_d = E / (V_D + A_D * (L - x_l))
            f_p_c = c_c * (K_b * dc / rc + A_C * v)
            f_p_d = c_d * (-K_b * dd / rd - A_D * v)
            force -= p_c * A_C - p_d * A_D + fric(v)
            f = [v, force * inv_m, f_p, f_p_c, f_p_d, 0.0]
        else:
            f = [v, force * inv_m, f_p]
        if not jac:
            return f, None
        j_vv = -fslope(v, v + 2.0 * h * force * inv_m) * inv_m
        jj = [c4 * (dflow(z, p_l) - C_L), -c4 * A, A * inv_m, -k_x * inv_m,
              2.0 * j_vv if ant else j_vv]
        if ant:
            jj += [-c_c * K_b * (0.5 * dc * dc + reg2) / (qc2 * rc), c_c * A_C,
                   -c_d * K_b * (0.5 * dd * dd + reg2) / (qd2 * rd), -c_d * A_D,
                   -A_C * inv_m, A_D * inv_m]
        return f, jj

    def solve(j, r, g):
        j_pp, j_pv, j_vp, j_vx, j_vv = j[:5]
        dp_ = 1.0 - g * j_pp
        lhs = 1.0 - g * j_vv - g * g * (j_vp * j_pv / dp_ + j_vx)
        rhs_ = r[1] + g * (j_vp * r[2] / dp_ + j_vx * r[0])
        if ant:
            j_cc, j_cv, j_dd, j_dv, j_vc, j_vd = j[5:]
            dc_ = 1.0 - g * j_cc
            dd_ = 1.0 - g * j_dd
            lhs -= g * g * (j_vc * j_cv / dc_ + j_vd * j_dv / dd_)
            rhs_ += g * (j_vc * r[3] / dc_ + j_vd * r[4] / dd_)
            dv = rhs_ / lhs
            return [r[0] + g * dv, dv, (r[2] + g * j_pv * dv) / dp_,
                    (r[3] + g * j_cv * dv) / dc_, (r[4] + g * j_dv * dv) / dd_, 0.0]
        dv = rhs_ / lhs
        return [r[0] + g * dv, dv, (r[2] + g * j_pv * dv) / dp_]

    return rhs, solve, dz


def make_reduced(p: HydraulicParams, environment: str, f_load: float = 0.0):
    """ROS2 substep of the reduced model (C.12)-(C.15)."""
    K, P_S = p.K, p.P_S
    reg2 = p.dp_reg ** 2
    sqrt = math.sqrt

    def flow(z, p_l):
        arg = 0.5 * (P_S - p_l) if z > 0.0 else 0.5 * (P_S + p_l)
        return z * K * arg / sqrt(sqrt(arg * arg + reg2))

    def dflow(z, p_l):
        arg = 0.5 * (P_S - p_l) if z > 0.0 else 0.5 * (P_S + p_l)
        q2 = arg * arg + reg2
        az = z if z >= 0.0 else -z
        return -0.5 * az * K * (0.5 * arg * arg + reg2) / (q2 * sqrt(sqrt(q2)))

    fric, fslope = make_friction(p), make_jslope(p)
    rhs, solve, dz = _reduced_core(p, environment, flow, dflow, fric, fslope, f_load)
    g0 = GAMMA

    def substep(s, u, h):
        z = dz(u)
        g = g0 * h
        f0, j = rhs(s, z, h, True)
        k1 = solve(j, f0, g)
        s1 = [a + h * b for a, b in zip(s, k1)]
        f1, _ = rhs(s1, z, h, False)
        k2 = solve(j, [a - 2.0 * b for a, b in zip(f1, k1)], g)
        return [a + h * (1.5 * b + 0.5 * c) for a, b, c in zip(s, k1, k2)]

    return substep


def make_pwa(p: HydraulicParams, environment: str, pwa_flow, f_load: float = 0.0):
    """Linearly-implicit trapezoidal substep of the PWA model (C.16)-(C.28)."""
    rhs, solve, dz = _reduced_core(p, environment, pwa_flow.flow, pwa_flow.dq_dp,
                                   make_pwa_friction(p), make_pwa_jslope(p), f_load)

    def substep(s, u, h):
        z = dz(u)
        f0, j = rhs(s, z, h, True)
        if j[3] == 0.0:      # no contact spring in J: one trapezoidal stage
            d = solve(j, f0, 0.5 * h)
            return [a + h * b for a, b in zip(s, d)]
        g = GAMMA * h        # contact: ROS2 (L-stable), as make_pwa_fast
        k1 = solve(j, f0, g)
        f1, _ = rhs([a + h * b for a, b in zip(s, k1)], z, h, False)
        k2 = solve(j, [a - 2.0 * b for a, b in zip(f1, k1)], g)
        return [a + h * (1.5 * b + 0.5 * c) for a, b, c in zip(s, k1, k2)]

    return substep


def _valve_coefficients(zeta: float, g0: float):
    """``coef(h, w0)`` -> per-step constants of the full-order kernels, cached on (h, w0).

    Returns ``(g, tzw, w2, e1, det, ve, va, vb, vc, vd)``: the ROS2 valve block and the exact
    valve update ``nu' = u + ve (va y + vb nu_dot)``, ``nu_dot' = ve (vc y + vd nu_dot)``
    (``y = nu - u``), the same expressions as :func:`valve_exact` evaluated once per change
    of ``h`` or ``omega0`` (``ve`` is None for ``zeta >= 1``: no exact valve update).
    """
    exact = zeta < 1.0
    root = math.sqrt(1.0 - zeta * zeta) if exact else 0.0
    exp, cos, sin = math.exp, math.cos, math.sin
    last = [None, None, None]

    def coef(h, w0):
        if h == last[0] and w0 == last[1]:
            return last[2]
        g = g0 * h
        tzw = 2.0 * zeta * w0
        w2 = w0 * w0
        e1 = 1.0 + g * tzw
        det = e1 + g * g * w2
        if exact:
            wd = w0 * root
            zw = zeta * w0
            e = exp(-zw * h)
            c = cos(wd * h)
            sn = sin(wd * h)
            out = (g, tzw, w2, e1, det, e, c + zw / wd * sn, sn / wd, -w0 * w0 * sn / wd,
                   c - zw / wd * sn)
        else:
            out = (g, tzw, w2, e1, det, None, 0.0, 0.0, 0.0, 0.0)
        last[0], last[1], last[2] = h, w0, out
        return out

    return coef



#: Contact forces at position ``{x}``: the hard stop (flag ``stop``, pushing only, (D.14))
#: and the cylinder's own end stops at 0 and ``L``.
CONTACT_FORCE_SOURCE = """\
%if stop
if {x} > x_s:
    force -= c_stop * ({x} - x_s)
%end
if {x} < 0.0:
    force -= c_end * {x}
elif {x} > L:
    force -= c_end * ({x} - L)
"""

#: The contact springs in the Jacobian ``k_x``: a stop within ``ah = 2 h |x_dot|``.
CONTACT_JACOBIAN_SOURCE = """\
%if stop
k_x = c_stop if x - x_s + ah > 0.0 else 0.0
%else
k_x = 0.0
%end
if x < ah or x > L - ah:
    k_x += c_end
"""

#: The antagonist's chambers (E.4.2) at rod position ``{x}``, velocity ``{v}``: the pressure
#: rates ``{f_c}``, ``{f_d}`` of the left cap (fed by the PRV through the BDCV) and rod
#: (to tank) chambers, with the regularised orifice roots ``rc``, ``rd`` kept for J.
ANTAGONIST_SOURCE = """\
dc = p_prv - {p_c}
dd = {p_d} - P_T
qc2 = dc * dc + reg2
qd2 = dd * dd + reg2
rc = sqrt(sqrt(qc2))
rd = sqrt(sqrt(qd2))
c_c = E / (VC0 - A_C * {x})
c_d = E / (VD0 + A_D * {x})
{f_c} = c_c * (K_b * dc / rc + A_C * {v})
{f_d} = c_d * (-K_b * dd / rd - A_D * {v})
"""

#: The antagonist chambers' part of J (after :data:`ANTAGONIST_SOURCE` at the stage-one state)
#: and their diagonal of ``I - g J``.
ANTAGONIST_JACOBIAN_SOURCE = """\
j_cc = -c_c * K_b * (0.5 * dc * dc + reg2) / (qc2 * rc)
j_dd = -c_d * K_b * (0.5 * dd * dd + reg2) / (qd2 * rd)
j_cv = c_c * A_C
j_dv = -c_d * A_D
dc_ = 1.0 - g * j_cc
dd_ = 1.0 - g * j_dd
"""

#: Right-hand side of the full-order model (C.1)-(C.11) at the stage whose state names end
#: in ``{s}``: the pressure rates ``r2``, ``r3`` (``r6``, ``r7`` with ``ant``) and ``force``.
FULL_ORDER_RHS_SOURCE = """\
%deadzone nu{s} z
if z > 0.0:
    da = P_S - p_a{s}
    db = p_b{s} - P_T
else:
    da = p_a{s} - P_T
    db = P_S - p_b{s}
qa2 = da * da + reg2
qb2 = db * db + reg2
ra = sqrt(sqrt(qa2))
rb = sqrt(sqrt(qb2))
zk = z * K
c_a = E / (V_A + A_A * x{s})
c_b = E / (VBL - A_B * x{s})
leak = C_L * (p_a{s} - p_b{s})
r2 = c_a * (zk * da / ra - A_A * v{s} - leak)
r3 = c_b * (-zk * db / rb + A_B * v{s} + leak)
%stribeck v{s}
%if ant
%antagonist x{s} v{s} p_c{s} p_d{s} r6 r7
fr = f_cs + f_visc
force = p_a{s} * A_A - p_b{s} * A_B - 2.0 * fr - f_load - p_c{s} * A_C + p_d{s} * A_D
%else
force = p_a{s} * A_A - p_b{s} * A_B - f_cs - f_visc - f_load
%end
%contact_force x{s}
"""

#: Full-order family (C.1)-(C.11), ROS2, flags ``stop`` (the hard stop at ``x_s``) and ``ant``
#: (the antagonist of E.4.2, three more states, both cylinders' friction).
FULL_ORDER_TEMPLATE = """\
def substep(s, u, h, w0):
    nu, nud, p_a, p_b, x, v[[ant: , p_c, p_d, p_prv]] = s
    g, tzw, w2, e1, det, ve, va, vb, vc, vd = coef(h, w0)
    ah = 2.0 * h * (v if v >= 0.0 else -v)
    %contact_jacobian
    j_vx = -k_x * inv_m
    # ---- stage one, at s
    %full_order_rhs
    r1 = w2 * (u - nu) - tzw * nud
    r5 = force * inv_m
    azk = zk if zk >= 0.0 else -zk
    j_aa = -c_a * (azk * (0.5 * da * da + reg2) / (qa2 * ra) + C_L)
    j_bb = -c_b * (azk * (0.5 * db * db + reg2) / (qb2 * rb) + C_L)
    j_av = -c_a * A_A
    j_bv = c_b * A_B
    # friction slope (make_jslope; both cylinders' friction with the antagonist)
    vp = v + 2.0 * h * r5
    %stribeck_slope v vp
    j_vv = -[[ant: 2.0 * ]]sl * inv_m
    da_ = 1.0 - g * j_aa
    db_ = 1.0 - g * j_bb
    ia = g * j_va / da_
    ib = g * j_vb / db_
%if ant
    %antagonist_jacobian
    ic = g * j_vc / dc_
    id_ = g * j_vd / dd_
    gcv = g * j_cv
    gdv = g * j_dv
%end
    lhs = (1.0 - g * j_vv - g * (ia * j_av + ib * j_bv[[ant:  + ic * j_cv + id_ * j_dv]])
           - g * g * j_vx)
    gjx = g * j_vx
    gav = g * j_av
    gbv = g * j_bv
    dv = (r5 + ia * r2 + ib * r3[[ant:  + ic * r6 + id_ * r7]] + gjx * v) / lhs
    k0 = (e1 * nud + g * r1) / det
    k1 = (r1 - g * w2 * nud) / det
    k2 = (r2 + gav * dv) / da_
    k3 = (r3 + gbv * dv) / db_
    k4 = v + g * dv
    k5 = dv
    # ---- stage two, at s + h k
    nu_ = nu + h * k0
    nud_ = nud + h * k1
    p_a_ = p_a + h * k2
    p_b_ = p_b + h * k3
    x_ = x + h * k4
    v_ = v + h * k5
%if ant
    k6 = (r6 + gcv * dv) / dc_
    k7 = (r7 + gdv * dv) / dd_
    p_c_ = p_c + h * k6
    p_d_ = p_d + h * k7
%end
    %full_order_rhs _
    r0 = nud_ - 2.0 * k0
    r1 = w2 * (u - nu_) - tzw * nud_ - 2.0 * k1
    r2 -= 2.0 * k2
    r3 -= 2.0 * k3
    r4 = v_ - 2.0 * k4
    r5 = force * inv_m - 2.0 * k5
%if ant
    r6 -= 2.0 * k6
    r7 -= 2.0 * k7
%end
    dv = (r5 + ia * r2 + ib * r3[[ant:  + ic * r6 + id_ * r7]] + gjx * r4) / lhs
    if ve is not None:
        y = nu - u
        nu_n = u + ve * (va * y + vb * nud)
        nud_n = ve * (vc * y + vd * nud)
    else:
        nu_n = nu + h * (1.5 * k0 + 0.5 * ((e1 * r0 + g * r1) / det))
        nud_n = nud + h * (1.5 * k1 + 0.5 * ((r1 - g * w2 * r0) / det))
    return [nu_n, nud_n,
            p_a + h * (1.5 * k2 + 0.5 * ((r2 + gav * dv) / da_)),
            p_b + h * (1.5 * k3 + 0.5 * ((r3 + gbv * dv) / db_)),
            x + h * (1.5 * k4 + 0.5 * (r4 + g * dv)), v + h * (1.5 * k5 + 0.5 * dv),
%if ant
            p_c + h * (1.5 * k6 + 0.5 * ((r6 + gcv * dv) / dc_)),
            p_d + h * (1.5 * k7 + 0.5 * ((r7 + gdv * dv) / dd_)),
            p_prv]
%else
            ]
%end
"""


def _antagonist_constants(p: HydraulicParams) -> dict:
    """The left cylinder of E.4.2 (its chambers' volumes written as affine in ``x``)."""
    A_C, A_D, V_C, V_D, L, x_s = p.A_C, p.A_D, p.V_C, p.V_D, p.stroke, p.x_s
    return {'A_C': A_C, 'A_D': A_D,
            'K_b': p.K_bdcv * p.bdcv_opening,   # the BDCV at its feed-forward opening (E.4.2)
            'VC0': V_C + A_C * x_s,             # V_C + A_C (x_s - x) = VC0 - A_C x
            'VD0': V_D + A_D * (L - x_s)}       # V_D + A_D (L - x_s + x) = VD0 + A_D x


def _mechanics_constants(p: HydraulicParams, ant: bool) -> dict:
    inv_m = 1.0 / (p.m + p.m_left) if ant else 1.0 / p.m
    out = {'x_s': p.x_s, 'c_stop': p.c_stop, 'c_end': p.c_end, 'L': p.stroke, 'inv_m': inv_m,
           'reg2': p.dp_reg ** 2, 'E': p.E, 'C_L': p.C_L, 'P_T': p.P_T}
    if ant:
        out.update(_antagonist_constants(p), j_vc=-p.A_C * inv_m, j_vd=p.A_D * inv_m)
    return out


def _full_order(p: HydraulicParams, environment: str, f_load: float):
    ant = environment == 'antagonist'
    A_A, A_B = p.A_A, p.A_B
    consts = {**_mechanics_constants(p, ant), **_stribeck_constants(p),
              **_deadzone_constants(p), 'A_A': A_A, 'A_B': A_B, 'K': p.K, 'V_A': p.V_A,
              'VBL': p.V_B + A_B * p.stroke, 'P_S': p.P_S, 'f_load': f_load,
              'coef': _valve_coefficients(p.valve_zeta, GAMMA)}
    consts['j_va'] = A_A * consts['inv_m']
    consts['j_vb'] = -A_B * consts['inv_m']
    return _generate(FULL_ORDER_TEMPLATE, {'stop': environment != 'free', 'ant': ant}, consts)


def make_full_order_fast(p: HydraulicParams, environment: str, f_load: float = 0.0):
    """Flat ROS2 substep of the full-order model, free or hard stop (no lists, no calls
    but the math functions): the hot loop of the closed-loop scenarios.

    The same equations and Jacobian as :func:`make_full_order`, generated from
    :data:`FULL_ORDER_TEMPLATE`: the two stages written out, the friction slope of
    :func:`make_jslope` inlined (reusing the stage-one friction terms when it is taken at the
    current velocity) and the valve update's coefficients cached while ``h`` and ``omega0``
    stay the same.
    """
    if environment not in ('free', 'hard_stop'):
        raise ValueError(f'make_full_order_fast: environment must be free or hard_stop, got '
                         f'{environment!r} (make_full_order_antagonist_fast)')
    return _full_order(p, environment, f_load)


def make_full_order_antagonist_fast(p: HydraulicParams, f_load: float = 0.0):
    """Flat ROS2 substep of the full-order model coupled to the antagonist (E.4.2).

    State ``(nu, nu_dot, P_A, P_B, x, x_dot, P_C, P_D, P_PRV)``; the same equations and
    Jacobian as :func:`make_full_order` with ``environment='antagonist'``, generated from
    :data:`FULL_ORDER_TEMPLATE` as :func:`make_full_order_fast` is.
    """
    return _full_order(p, 'antagonist', f_load)


#: Right-hand side of the reduced (``pwa`` off, (C.12)-(C.15)) or PWA (``pwa``, (C.16)-(C.28),
#: ``Q_L = C_q z``) model at the stage whose state names end in ``{s}``: the load pressure
#: rate ``r2`` (``r3``, ``r4`` of the antagonist's chambers with ``ant``) and ``force``.
REDUCED_RHS_SOURCE = """\
%if pwa
pt = sg * p_l{s}
%cell pt i cb
r2 = c4 * (z * (ck[i] * pt + cd[i]) - A * v{s} - C_L * p_l{s})
%pwa_friction v{s} j
%else
arg = 0.5 * (P_S - sg * p_l{s})
q2 = arg * arg + reg2
r = sqrt(sqrt(q2))
r2 = c4 * (zk * arg / r - A * v{s} - C_L * p_l{s})
%stribeck v{s}
%end
%if ant
fr = [[pwa: f_k + f_d]][[!pwa: f_cs + f_visc]]
%antagonist x{s} v{s} p_c{s} p_d{s} r3 r4
force = p_l{s} * A - 2.0 * fr - f_load - p_c{s} * A_C + p_d{s} * A_D
%else
force = p_l{s} * A - [[pwa: f_k - f_d]][[!pwa: f_cs - f_visc]] - f_load
%end
%contact_force x{s}
"""

#: Reduced family: the reduced model (``pwa`` off: ROS2) or the PWA model (``pwa``: away from
#: the stops one linearly-implicit trapezoidal stage, exact trapezoid inside a cell; with a
#: contact spring in J, ROS2 with the same Jacobian, since the trapezoid does not damp the
#: under-resolved contact oscillation, its R(inf) = -1); flags ``stop`` (hard stop) and
#: ``ant`` (the antagonist, state ``(x, x_dot, P_L, P_C, P_D, P_PRV)``, both cylinders'
#: friction).
REDUCED_TEMPLATE = """\
def substep(s, u, h):
    x, v, p_l[[ant: , p_c, p_d, p_prv]] = s
    %deadzone u z
    zk = z * K
    sg = 1.0 if z > 0.0 else -1.0
    az = z if z >= 0.0 else -z
    ah = 2.0 * h * (v if v >= 0.0 else -v)
    %contact_jacobian
%if pwa
    trap = not k_x
    g = 0.5 * h if trap else g0 * h
%else
    g = g0 * h
%end
    j_vx = -k_x * inv_m
    # ---- stage one, at s
    %reduced_rhs
    r1 = force * inv_m
    # friction slope for J (make_pwa_jslope, make_jslope)
    vp = v + 2.0 * h * r1
%if pwa
    j_pp = c4 * (az * ck[i] - C_L)
    %pwa_slope v vp j
%elif ant
    j_pp = -c4 * (0.5 * az * K * (0.5 * arg * arg + reg2) / (q2 * r) + C_L)
    %stribeck_slope v vp
%else
    azk = zk if zk >= 0.0 else -zk
    j_pp = -c4 * (0.5 * azk * (0.5 * arg * arg + reg2) / (q2 * r) + C_L)
    %stribeck_slope v vp
%end
    j_vv = -[[ant: 2.0 * ]]sl * inv_m
%if ant
    %antagonist_jacobian
%end
    dp_ = 1.0 - g * j_pp
    lhs = (1.0 - g * j_vv - g * g * (j_vp * j_pv / dp_ + j_vx
                                     [[ant: + j_vc * j_cv / dc_ + j_vd * j_dv / dd_]]))
    dv = (r1 + g * (j_vp * r2 / dp_ + j_vx * v
                    [[ant: + j_vc * r3 / dc_ + j_vd * r4 / dd_]])) / lhs
    k0 = v + g * dv
    k1 = dv
    k2 = (r2 + g * j_pv * dv) / dp_
%if ant
    k3 = (r3 + g * j_cv * dv) / dc_
    k4 = (r4 + g * j_dv * dv) / dd_
%end
%if pwa
    if trap:
        return [x + h * k0, v + h * k1, p_l + h * k2[[ant: , p_c + h * k3, p_d + h * k4, p_prv]]]
%end
    # ---- stage two, at s + h k
    x_ = x + h * k0
    v_ = v + h * k1
    p_l_ = p_l + h * k2
%if ant
    p_c_ = p_c + h * k3
    p_d_ = p_d + h * k4
%end
    %reduced_rhs _
    r0 = v_ - 2.0 * k0
    r1 = force * inv_m - 2.0 * k1
    r2 -= 2.0 * k2
%if ant
    r3 -= 2.0 * k3
    r4 -= 2.0 * k4
%end
    dv = (r1 + g * (j_vp * r2 / dp_ + j_vx * r0
                    [[ant: + j_vc * r3 / dc_ + j_vd * r4 / dd_]])) / lhs
    return [x + h * (1.5 * k0 + 0.5 * (r0 + g * dv)), v + h * (1.5 * k1 + 0.5 * dv),
            p_l + h * (1.5 * k2 + 0.5 * ((r2 + g * j_pv * dv) / dp_)),
%if ant
            p_c + h * (1.5 * k3 + 0.5 * ((r3 + g * j_cv * dv) / dc_)),
            p_d + h * (1.5 * k4 + 0.5 * ((r4 + g * j_dv * dv) / dd_)), p_prv]
%else
            ]
%end
"""


def _reduced_constants(p: HydraulicParams, ant: bool, f_load: float) -> dict:
    c4 = 4.0 * p.E / p.V_t
    inv_m = 1.0 / (p.m + p.m_left) if ant else 1.0 / p.m
    return {**_mechanics_constants(p, ant), **_stribeck_constants(p), **_deadzone_constants(p),
            'A': p.A_bar, 'K': p.K, 'P_S': p.P_S, 'c4': c4, 'f_load': f_load, 'g0': GAMMA,
            'j_pv': -c4 * p.A_bar, 'j_vp': p.A_bar * inv_m}


def _check_pwa_flow(pwa_flow, who: str) -> None:
    if pwa_flow.include_cqp or not pwa_flow.signed:
        raise ValueError(f'{who}: include_cqp or signed=False need make_pwa')


def _pwa_constants(p: HydraulicParams, pwa_flow, ant: bool, f_load: float) -> tuple[dict, dict]:
    fric, env_w = _pwa_friction_constants(p)
    cq, env_c = _cq_constants(pwa_flow)
    return {**_reduced_constants(p, ant, f_load), **fric, **cq}, {**env_w, **env_c}


def make_reduced_fast(p: HydraulicParams, environment: str, f_load: float = 0.0):
    """Flat ROS2 substep of the reduced model, free or hard stop (stages written out, the
    friction slope of :func:`make_jslope` inlined), from :data:`REDUCED_TEMPLATE`."""
    return _generate(REDUCED_TEMPLATE, {'pwa': False, 'stop': environment != 'free',
                                        'ant': False}, _reduced_constants(p, False, f_load))


def make_pwa_fast(p: HydraulicParams, environment: str, pwa_flow, f_load: float = 0.0):
    """Flat substep of the PWA model, free or hard stop, ``Q_L = C_q z``
    (:data:`REDUCED_TEMPLATE`).

    Away from the stops one linearly-implicit trapezoidal stage (exact trapezoid inside a
    cell); while a contact spring is in the Jacobian, ROS2 with the same Jacobian, since the
    trapezoid does not damp the under-resolved contact oscillation (its R(inf) = -1).
    """
    _check_pwa_flow(pwa_flow, 'make_pwa_fast')
    consts, env = _pwa_constants(p, pwa_flow, False, f_load)
    return _generate(REDUCED_TEMPLATE, {**env, 'pwa': True, 'stop': environment != 'free',
                                        'ant': False}, consts)


def make_reduced_antagonist_fast(p: HydraulicParams, pwa_flow=None, f_load: float = 0.0):
    """Flat substep of the reduced (``pwa_flow=None``, ROS2) or PWA (trapezoid, ROS2 near a
    stop) model coupled to the antagonist; state ``(x, x_dot, P_L, P_C, P_D, P_PRV)``. Same
    equations and Jacobian as :func:`make_reduced` / :func:`make_pwa` (antagonist), from
    :data:`REDUCED_TEMPLATE`.
    """
    if pwa_flow is None:
        return _generate(REDUCED_TEMPLATE, {'pwa': False, 'stop': True, 'ant': True},
                         _reduced_constants(p, True, f_load))
    _check_pwa_flow(pwa_flow, 'make_reduced_antagonist_fast')
    consts, env = _pwa_constants(p, pwa_flow, True, f_load)
    return _generate(REDUCED_TEMPLATE, {**env, 'pwa': True, 'stop': True, 'ant': True}, consts)


#: ``plant.step(u, dt)`` of the PWA model with :data:`REDUCED_TEMPLATE`'s (PWA) trapezoid
#: stage fused in (``stop``: hard stop; ``contact``: ``contact_substeps`` > ``substeps``).
PWA_PLANT_STEP_TEMPLATE = """\
def step(u: float, dt: float) -> None:
    u = checked_command(u, dt)
    plant._u = u
    s = plant._s
    x, v, p_l = s
    n = n0
%if contact
    if v > v_impact or v < -v_impact:
        reach = 2.0 * dt * (v if v >= 0.0 else -v)
        if ([[stop: x + reach > x_s or ]]x < reach or x > L - reach):
            n = nc
%end
    if n != 1:
        h = dt / n
        for _ in range(n):
            s = substep(s, u, h)
    else:
        ah = 2.0 * dt * (v if v >= 0.0 else -v)
        if [[stop: x - x_s + ah > 0.0 or ]]x < ah or x > L - ah:
            s = substep(s, u, dt)          # a contact spring in the Jacobian: ROS2
        else:
            # make_pwa_fast's substep without contact terms (none apply here)
            h = dt
            %deadzone u z au
            if z > 0.0:
                pt = p_l
                az = z
            else:
                pt = -p_l
                az = -z
            %cell pt i cb
            r2 = c4 * (z * (ck[i] * pt + cd[i]) - A * v - C_L * p_l)
            j_pp = c4 * (az * ck[i] - C_L)
            %pwa_friction v j
            r1 = (p_l * A - f_k - f_d - f_load) * inv_m
            vp = v + 2.0 * h * r1
            %pwa_slope v vp j
            j_vv = -sl * inv_m
            g = 0.5 * h
            dp_ = 1.0 - g * j_pp
            lhs = 1.0 - g * j_vv - g * g * (j_vp * j_pv / dp_)
            dv = (r1 + g * (j_vp * r2 / dp_)) / lhs
            s = [x + h * (v + g * dv), v + h * dv, p_l + h * ((r2 + g * j_pv * dv) / dp_)]
    plant._s = s
    plant.t += dt
    x = s[0]
%if stop
    pen = x - x_s
    plant._f_l = load if pen <= 0.0 else c_stop * pen + load
%else
    plant._f_l = load
%end
    if -pl_max <= s[2] <= pl_max and x_lo <= x <= x_hi and -1e3 < s[1] < 1e3:
        if plant._out_now:
            plant._out_now = set()
    else:
        check_range(s)
"""


def make_pwa_plant_step(p: HydraulicParams, environment: str, pwa_flow, f_load: float,
                        plant, substep, n0: int, nc: int, v_impact: float, check_range):
    """``plant.step(u, dt)`` of the PWA model (free or hard stop) with the substep fused in.

    The PWA model's substep is so cheap (~2 us) that the call, the state list and the
    plant's bookkeeping around it cost as much again. Away from every stop (no contact
    spring in the Jacobian, one substep) this closure does :func:`make_pwa_fast`'s
    arithmetic inline, expression for expression, so the state is bit for bit what
    ``substep`` gives (``test_bound_fast_step_equals_the_step_method``); near a stop, or
    with several substeps, it calls ``substep``. The bookkeeping is ``HydraulicPlant.step``'s.
    Generated from :data:`PWA_PLANT_STEP_TEMPLATE`.
    """
    if substep is None:
        raise ValueError("make_pwa_plant_step: needs make_pwa_fast's substep")
    _check_pwa_flow(pwa_flow, 'make_pwa_plant_step')
    consts, env = _pwa_constants(p, pwa_flow, False, f_load)
    consts.update(plant=plant, substep=substep, n0=n0, nc=nc, v_impact=v_impact,
                  check_range=check_range, checked_command=checked_command,
                  pl_max=plant._pl_max, x_lo=-p.x_tol_report,
                  x_hi=p.stroke + p.x_tol_report, load=plant.load_force)
    return _generate(PWA_PLANT_STEP_TEMPLATE,
                     {**env, 'stop': environment != 'free', 'contact': nc > n0}, consts,
                     'step')
