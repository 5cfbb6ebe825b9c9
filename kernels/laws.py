"""Contact laws as small Taichi functions, one physical part each (normal, tangential, rolling).

Sign conventions for a contact between a and b: ``n`` points from b to a, ``overlap`` > 0 when touching,
``v_n`` = (v_a - v_b) . n (negative while approaching), ``v_t`` = (v_a - v_b) . t with t = (-n_y, n_x).
Normal forces are returned as the scalar pushing a along +n; tangential and rolling results act on a
(b gets the opposite). History values are returned updated, so the caller stores them.
"""
from __future__ import annotations

import taichi as ti


@ti.func
def larger(a, b):
    """max(a, b) as one compare and select (x86 ``maxsd``), for operands that are never NaN or -0.0 (peak
    forces and energies, a normal force against 0). ``ti.max`` is IEEE maxNum, which returns the number when
    the other operand is NaN: a NaN test and a blend on top of every max, in the hottest loops."""
    return ti.select(a > b, a, b)


@ti.func
def dashpot(damping_ratio, m_eff, stiffness):
    """Viscous coefficient c = 2 zeta sqrt(m* k) of a spring k with damping ratio zeta (from restitution)."""
    return 2.0 * damping_ratio * ti.sqrt(m_eff * stiffness)


@ti.func
def normal_linear(overlap, v_n, stiffness, damping):
    """Linear visco-elastic: F_n = k_n delta - c_n v_n (c_n from ``dashpot``)."""
    return stiffness * overlap - damping * v_n


@ti.func
def normal_hertz(overlap, v_n, youngs_effective, r_eff, m_eff, damping_factor):
    """Hertz with EDEM-style damping; returns (F_n, S_n) where S_n = 2 E* sqrt(R* delta)."""
    root = ti.sqrt(r_eff * overlap)
    s_n = 2.0 * youngs_effective * root
    f_n = 4.0 / 3.0 * youngs_effective * root * overlap - damping_factor * ti.sqrt(s_n * m_eff) * v_n
    return f_n, s_n


@ti.func
def normal_hysteretic(overlap, stiffness, restitution, max_overlap):
    """Walton-Braun: load with k1, unload with k2 = k1/e^2 (restitution = sqrt(k1/k2)); returns (F_n, max)."""
    f_n = 0.0
    new_max = max_overlap
    if overlap >= max_overlap:
        f_n = stiffness * overlap
        new_max = overlap
    else:
        k2 = stiffness / (restitution * restitution)
        f_n = ti.max(k2 * (overlap - max_overlap * (1.0 - stiffness / k2)), 0.0)
    return f_n, new_max


@ti.func
def tangential_spring(spring_force, v_t, k_t, c_t, friction, f_n, dt):
    """Incremental spring F_s += -k_t v_t dt with dashpot c_t, capped by Coulomb mu F_n.

    In 2D the spring is a scalar along the current tangent, so it turns with the contact normal exactly.
    While sliding the stored spring equals the sliding force (dashpot off), as in LAMMPS/LIGGGHTS.
    Returns (F_t, new spring force).
    """
    spring = spring_force - k_t * v_t * dt
    trial = spring - c_t * v_t
    cap = friction * larger(f_n, 0.0)
    f_t = trial
    if ti.abs(trial) > cap:
        f_t = cap if trial > 0.0 else -cap
        spring = f_t
    return f_t, spring


@ti.func
def rolling_constant(w_rel, rolling_friction, r_eff, f_n, i_eff, dt):
    """Constant directional torque -mu_r R* F_n sign(w_rel), never reversing w_rel within one step."""
    limit = rolling_friction * r_eff * ti.max(f_n, 0.0)
    stop = i_eff * ti.abs(w_rel) / dt
    m = ti.min(limit, stop)
    return -m if w_rel > 0.0 else m


@ti.func
def rolling_spring(spring_torque, w_rel, k_r, rolling_friction, r_eff, f_n, dt):
    """Elastic-plastic spring (Ai et al. 2011 type C without dashpot): M += -k_r w_rel dt, |M| <= mu_r R* F_n.

    Returns (M, new spring torque)."""
    m = spring_torque - k_r * w_rel * dt
    cap = rolling_friction * r_eff * ti.max(f_n, 0.0)
    if ti.abs(m) > cap:
        m = cap if m > 0.0 else -cap
    return m, m


@ti.func
def rotate(v, c, s):
    return ti.Vector([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@ti.func
def cross_w(w, r):
    """omega (scalar, out of plane) x r."""
    return ti.Vector([-w * r[1], w * r[0]])


@ti.func
def cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


@ti.func
def closest_on_segment(p, a, b):
    """Closest point of segment ab to p and where it lies: 0 inside, 1 at a, 2 at b."""
    ab = b - a
    length2 = ab.dot(ab)
    t = 0.0
    if length2 > 0.0:
        t = (p - a).dot(ab) / length2
    flag = 0
    if t <= 0.0:
        t = 0.0
        flag = 1
    elif t >= 1.0:
        t = 1.0
        flag = 2
    return a + t * ab, flag


@ti.func
def closest_on_arc(p, center, radius, start, sweep):
    """Closest point of a CCW arc (sweep > 0; sweep >= 2 pi is a full circle) to p, and 0/1/2 as above."""
    two_pi = 6.283185307179586
    u = p - center
    d = u.norm()
    full = sweep >= two_pi - 1e-12
    inside = full
    if not full:  # the angle test only for a partial arc (a drum wall is a full circle: no atan2)
        rel = ti.atan2(u[1], u[0]) - start
        rel = rel - two_pi * ti.floor(rel / two_pi)
        inside = rel <= sweep
    q = center + ti.Vector([radius, 0.0])
    flag = 0
    if d > 0.0 and inside:
        q = center + radius / d * u
    else:  # nearer endpoint (a full circle only gets here for p at its centre)
        q0 = center + radius * ti.Vector([ti.cos(start), ti.sin(start)])
        q1 = center + radius * ti.Vector([ti.cos(start + sweep), ti.sin(start + sweep)])
        q = q0
        flag = 1
        if (p - q1).norm_sqr() < (p - q0).norm_sqr():
            q = q1
            flag = 2
    return q, flag
