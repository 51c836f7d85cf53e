"""Integrator kernels of the rig models: closures over the parameters, scalar Python.

Each ``make_*`` returns ``substep(s, u, h[, w0]) -> list`` advancing the state list ``s`` by
``h`` seconds under valve command ``u``. Physics and integrator are described in
:mod:`pwa_plant.hydraulics.plant`; here they are written out flat for speed (the closed-loop
studies call them 10^5-10^6 times per run).

Jacobian choices (the W of the Rosenbrock-W method; any W keeps ROS2 second order, the
stiff parts must be in it for stability): the contact springs enter when the rod is within
``2 h |x_dot|`` of a stop (so a stage that enters contact is already treated implicitly), and
the friction slope is its maximum (at zero velocity) while ``|x_dot|`` is below
``friction_band`` (so a velocity reversal inside a step is treated implicitly).
"""

from __future__ import annotations

import math

from .params import HydraulicParams

__all__ = ['make_full_order', 'make_reduced', 'make_pwa', 'GAMMA']

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)   # ROS2 (Verwer et al. 1999)


def make_friction(p: HydraulicParams):
    """``(f(v), J-slope(v))`` of (C.11) as fast closures.

    The J slope is the maximum of ``f'`` (at ``v = 0``: ``gamma F_s + sigma``) inside the
    band ``|v| < 1.5 chi + 3 / gamma`` where the tanh and the Stribeck dip live, the local
    slope outside it.
    """
    fc, fs, sigma, chi, delta, gamma = p.stribeck.as_tuple()
    slope0 = gamma * fs + sigma
    band = 1.5 * chi + 3.0 / gamma
    dfs = fs - fc
    inv_chi = 1.0 / chi
    tanh = math.tanh
    exp = math.exp

    def friction(v: float) -> float:
        a = v * inv_chi
        if a < 0.0:
            a = -a
        return tanh(gamma * v) * (fc + dfs * exp(-(a ** delta))) + sigma * v

    def jslope(v: float) -> float:
        if -band < v < band:
            return slope0
        th = tanh(gamma * v)
        a = v * inv_chi
        if a < 0.0:
            a = -a
        ad = a ** delta
        e = exp(-ad)
        return gamma * (1.0 - th * th) * (fc + dfs * e) - th * dfs * e * delta * ad / v + sigma

    return friction, jslope


def make_full_order(p: HydraulicParams, environment: str):
    """ROS2 substep of the full-order model (C.1)-(C.11) in ``environment``."""
    friction, jslope = make_friction(p)
    A_A, A_B, K, E = p.A_A, p.A_B, p.K, p.E
    V_A, V_B, C_L, P_S, P_T, L = p.V_A, p.V_B, p.C_L, p.P_S, p.P_T, p.stroke
    zeta = p.valve_zeta
    dz = p.deadzone
    beta, alpha, kcr = dz.beta, dz.alpha, dz.k_creep
    cbr, sbr = dz.creep_break, dz.saturation_break
    reg2 = p.dp_reg ** 2
    stop = environment != 'free'
    ant = environment == 'antagonist'
    x_s, c_stop, c_end = p.x_s, p.c_stop, p.c_end
    mass = p.m + (p.m_left if ant else 0.0)
    inv_m = 1.0 / mass
    A_C, A_D, V_C, V_D, K_b = p.A_C, p.A_D, p.V_C, p.V_D, p.K_bdcv
    g0 = GAMMA
    sqrt = math.sqrt

    def rhs(s, u, w0, h, jac):
        nu = s[0]
        nud = s[1]
        p_a = s[2]
        p_b = s[3]
        x = s[4]
        v = s[5]
        # dead-zone / saturation / creep, Table C.4
        an = nu if nu >= 0.0 else -nu
        if an <= cbr:
            z = kcr * nu
        elif an < sbr:
            z = nu - beta if nu > 0.0 else nu + beta
        else:
            z = alpha if nu > 0.0 else -alpha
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
        force = p_a * A_A - p_b * A_B - friction(v)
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
        j_vv = -jslope(v) * inv_m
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

    def substep(s, u, h, w0):
        g = g0 * h
        e1 = 1.0 + 2.0 * g * zeta * w0
        det = e1 + g * g * w0 * w0
        f0, j = rhs(s, u, w0, h, True)
        k1 = solve(j, f0, g, w0, det, e1)
        s1 = [a + h * b for a, b in zip(s, k1)]
        f1, _ = rhs(s1, u, w0, h, False)
        k2 = solve(j, [a - 2.0 * b for a, b in zip(f1, k1)], g, w0, det, e1)
        return [a + h * (1.5 * b + 0.5 * c) for a, b, c in zip(s, k1, k2)]

    return substep


def _reduced_core(p: HydraulicParams, environment: str, flow, dflow, fric, fslope):
    """The shared reduced/PWA mechanics; ``flow(z, p_l, jac)`` gives ``(Q_L, dQ_L/dP_L)``."""
    A, E, V_t, C_L, P_T, L = p.A_bar, p.E, p.V_t, p.C_L, p.P_T, p.stroke
    dz = p.deadzone
    reg2 = p.dp_reg ** 2
    stop = environment != 'free'
    ant = environment == 'antagonist'
    x_s, c_stop, c_end = p.x_s, p.c_stop, p.c_end
    mass = p.m + (p.m_left if ant else 0.0)
    inv_m = 1.0 / mass
    A_C, A_D, V_C, V_D, K_b = p.A_C, p.A_D, p.V_C, p.V_D, p.K_bdcv
    c4 = 4.0 * E / V_t
    sqrt = math.sqrt

    def rhs(s, z, h, jac):
        x = s[0]
        v = s[1]
        p_l = s[2]
        q = flow(z, p_l)
        f_p = c4 * (q - A * v - C_L * p_l)
        force = p_l * A - fric(v)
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
        j_vv = -fslope(v) * inv_m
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


def make_reduced(p: HydraulicParams, environment: str):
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

    fric, fslope = make_friction(p)
    rhs, solve, dz = _reduced_core(p, environment, flow, dflow, fric, fslope)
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


def make_pwa(p: HydraulicParams, environment: str, pwa_flow):
    """Linearly-implicit trapezoidal substep of the PWA model (C.16)-(C.28)."""
    lin = p.stribeck_linearised
    wb, wk, wd = lin.breaks, lin.slopes, lin.offsets
    k_max = max(wk)
    # the J slope near zero velocity: the steepest cell (IV), as make_friction does
    band = 2.0 * max(abs(wb[2]), abs(wb[3]))

    def fric(v):
        i = 0
        for b in wb:
            if v < b:
                break
            i += 1
        return wk[i] * v + wd[i]

    def fslope(v):
        if -band < v < band:
            return k_max
        i = 0
        for b in wb:
            if v < b:
                break
            i += 1
        return wk[i]

    rhs, solve, dz = _reduced_core(p, environment, pwa_flow.flow, pwa_flow.dq_dp, fric, fslope)

    def substep(s, u, h):
        z = dz(u)
        f0, j = rhs(s, z, h, True)
        d = solve(j, f0, 0.5 * h)
        return [a + h * b for a, b in zip(s, d)]

    return substep
