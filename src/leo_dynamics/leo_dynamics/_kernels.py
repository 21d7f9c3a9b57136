"""Compiled (numba) kernels of the propagator: the force-model right-hand side and DOP853.

Private module: :mod:`leo_dynamics.propagation` is the public entry point, and
:mod:`leo_dynamics.forces` holds the readable numpy versions of the same force models
(the tests check that both agree).

State layout: one flat vector ``y`` of length 6 N, spacecraft ``k`` at ``y[6k:6k+6]`` =
(x, y, z, vx, vy, vz) in ``eci`` [m, m/s]; all spacecraft form one system with one step
sequence.

Integrator: the explicit Runge-Kutta pair DOP853 of Dormand & Prince with its 7th-order dense
output (Hairer, Norsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
Sec. II.5 and II.6; code at http://www.unige.ch/~hairer/software.html). The tableau is read
at import from :mod:`scipy.integrate._ivp.dop853_coefficients`, which transcribes Hairer's;
the error estimate (the combined 5th/3rd order estimate of Hairer's code) and the step-size
controller follow scipy's ``DOP853`` so that both behave alike.
"""

from __future__ import annotations

import math
import os

import numpy as np
from numba import njit


def _dop853_coefficients():
    """scipy's ``scipy/integrate/_ivp/dop853_coefficients.py`` (it imports numpy only),
    loaded from its file: importing it as a module first runs ``scipy.integrate``'s
    ``__init__`` (quadrature, BVP, scipy.special: ~0.4 s of every propagator process's
    start), none of which the tableau needs. The usual import where the file is not there."""
    import importlib.util
    spec = importlib.util.find_spec('scipy')
    for root in (spec.submodule_search_locations or []) if spec is not None else []:
        path = os.path.join(root, 'integrate', '_ivp', 'dop853_coefficients.py')
        if os.path.isfile(path):
            module_spec = importlib.util.spec_from_file_location(
                'leo_dynamics._dop853_coefficients', path)
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
            return module
    from scipy.integrate._ivp import dop853_coefficients
    return dop853_coefficients


_dop = _dop853_coefficients()

N_STAGES = _dop.N_STAGES                      # 12 stages of the 8th-order method
N_STAGES_EXTENDED = _dop.N_STAGES_EXTENDED    # 16 with the 3 extra dense-output stages
INTERPOLATOR_POWER = _dop.INTERPOLATOR_POWER  # 7: degree of the dense output polynomial

A = np.ascontiguousarray(_dop.A[:N_STAGES, :N_STAGES])
B = np.ascontiguousarray(_dop.B)
C = np.ascontiguousarray(_dop.C[:N_STAGES])
E3 = np.ascontiguousarray(_dop.E3)
E5 = np.ascontiguousarray(_dop.E5)
D = np.ascontiguousarray(_dop.D)
A_EXTRA = np.ascontiguousarray(_dop.A[N_STAGES + 1:])
C_EXTRA = np.ascontiguousarray(_dop.C[N_STAGES + 1:])

#: Step-size controller constants (Hairer's; scipy uses the same).
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
#: The error estimate is of order 7: the step scales with error^(-1/8).
ERROR_EXPONENT = -1.0 / 8.0

# Slots of the integrator's scalar state vector (a float array shared with Python).
T_COMMITTED = 0   # time of the last committed step point
H_NEXT = 1        # proposed size of the next step (0: select an initial step)
T_PENDING = 2     # end of the pending step
HAS_PENDING = 3   # 1.0 when a computed step crossing the last t_end is held
N_RHS = 4         # right-hand-side evaluations so far
N_ACCEPTED = 5    # accepted steps
N_REJECTED = 6    # rejected steps
N_SCALARS = 7

# Return codes of advance_kernel.
OK = 0
STEP_TOO_SMALL = 1
BELOW_SURFACE = 2

DRAG_NONE = 0
DRAG_EXPONENTIAL = 1


@njit(cache=True)
def exponential_density(altitude, atm_h0, atm_rho0, atm_scale):
    """Density [kg/m^3] at ``altitude`` [m] of the piecewise exponential atmosphere.

    Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed., Sec. 8.6.2 and
    Table 8-4: rho = rho0 exp(-(h - h0) / H) with the layer whose base h0 is the highest
    below h; below the first base the first layer is extrapolated, above 1000 km the last.
    """
    layer = 0
    for j in range(atm_h0.shape[0] - 1, -1, -1):
        if altitude >= atm_h0[j]:
            layer = j
            break
    return atm_rho0[layer] * math.exp(-(altitude - atm_h0[layer]) / atm_scale[layer])


@njit(cache=True)
def rhs(t, y, dydt, mu, radius, zonals, degree, rotation_rate, drag_model, inv_ballistic,
        atm_h0, atm_rho0, atm_scale):
    """Time derivative of the stacked state: point mass + zonals J2..J_degree + drag.

    Zonal gravity from the gradient of the zonal potential
    U = (mu / r) sum_n J_n (Re / r)^n P_n(s), s = z / r (Vallado 4th ed. Sec. 8.6.1), with the
    Legendre polynomials and their derivatives by the recursions
    n P_n = (2n - 1) s P_{n-1} - (n - 1) P_{n-2} and P'_n = s P'_{n-1} + n P_{n-1}
    (Montenbruck & Gill, *Satellite Orbits*, Sec. 3.2):

        a = (mu / r^2) [ (-1 + sum_n J_n (Re/r)^n ((n + 1) P_n + s P'_n)) r_hat
                         - (sum_n J_n (Re/r)^n P'_n) z_hat ]

    which for n = 2 is Vallado's Eq. (8-30). Drag: a = -(1/2) rho |v_rel| v_rel / B with
    v_rel = v - omega_E x r (atmosphere co-rotating with the Earth), B = m / (C_D A) the
    ballistic coefficient [kg/m^2] (``inv_ballistic`` = 1 / B, 0 for no drag), rho from
    :func:`exponential_density` at the spherical altitude |r| - Re.
    """
    n_sc = y.shape[0] // 6
    for k in range(n_sc):
        o = 6 * k
        x = y[o]
        yy = y[o + 1]
        z = y[o + 2]
        vx = y[o + 3]
        vy = y[o + 4]
        vz = y[o + 5]
        r2 = x * x + yy * yy + z * z
        r = math.sqrt(r2)
        s = z / r
        radial = -1.0
        polar = 0.0
        if degree >= 2:
            p_prev2 = 1.0   # P_0
            p_prev = s      # P_1
            dp_prev = 1.0   # P'_1
            ratio = radius / r
            re_over_r = ratio
            for n in range(2, degree + 1):
                p_n = ((2.0 * n - 1.0) * s * p_prev - (n - 1.0) * p_prev2) / n
                dp_n = s * dp_prev + n * p_prev
                ratio *= re_over_r
                radial += zonals[n] * ratio * ((n + 1.0) * p_n + s * dp_n)
                polar += zonals[n] * ratio * dp_n
                p_prev2 = p_prev
                p_prev = p_n
                dp_prev = dp_n
        g = mu / r2
        ax = g * radial * x / r
        ay = g * radial * yy / r
        az = g * (radial * s - polar)
        if drag_model == DRAG_EXPONENTIAL and inv_ballistic[k] > 0.0:
            rho = exponential_density(r - radius, atm_h0, atm_rho0, atm_scale)
            wx = vx + rotation_rate * yy
            wy = vy - rotation_rate * x
            wz = vz
            w = math.sqrt(wx * wx + wy * wy + wz * wz)
            c = -0.5 * rho * w * inv_ballistic[k]
            ax += c * wx
            ay += c * wy
            az += c * wz
        dydt[o] = vx
        dydt[o + 1] = vy
        dydt[o + 2] = vz
        dydt[o + 3] = ax
        dydt[o + 4] = ay
        dydt[o + 5] = az


@njit(cache=True)
def _error_scale(y_a, y_b, rtol, scale):
    """Per-component error scale rtol * max(|r|) (positions) or rtol * max(|v|) (velocities).

    Scaled by each spacecraft's position or speed magnitude rather than componentwise, so the
    control does not depend on the orientation of the frame and a component passing through
    zero does not force tiny steps.
    """
    n_sc = y_a.shape[0] // 6
    for k in range(n_sc):
        o = 6 * k
        ra = math.sqrt(y_a[o] ** 2 + y_a[o + 1] ** 2 + y_a[o + 2] ** 2)
        rb = math.sqrt(y_b[o] ** 2 + y_b[o + 1] ** 2 + y_b[o + 2] ** 2)
        va = math.sqrt(y_a[o + 3] ** 2 + y_a[o + 4] ** 2 + y_a[o + 5] ** 2)
        vb = math.sqrt(y_b[o + 3] ** 2 + y_b[o + 4] ** 2 + y_b[o + 5] ** 2)
        sr = rtol * max(ra, rb)
        sv = rtol * max(va, vb)
        for j in range(3):
            scale[o + j] = sr
            scale[o + 3 + j] = sv


@njit(cache=True)
def _rms(values, scale):
    total = 0.0
    for j in range(values.shape[0]):
        q = values[j] / scale[j]
        total += q * q
    return math.sqrt(total / values.shape[0])


@njit(cache=True)
def _initial_step(t, y, f, rtol, work, f1, scale, mu, radius, zonals, degree, rotation_rate,
                  drag_model, inv_ballistic, atm_h0, atm_rho0, atm_scale):
    """Starting step size (Hairer et al., Sec. II.4, "Starting step size"; as scipy's)."""
    _error_scale(y, y, rtol, scale)
    d0 = _rms(y, scale)
    d1 = _rms(f, scale)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    for j in range(y.shape[0]):
        work[j] = y[j] + h0 * f[j]
    rhs(t + h0, work, f1, mu, radius, zonals, degree, rotation_rate, drag_model,
        inv_ballistic, atm_h0, atm_rho0, atm_scale)
    for j in range(y.shape[0]):
        work[j] = f1[j] - f[j]
    d2 = _rms(work, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1)


@njit(cache=True)
def _rk_stages(t, y, f, h, K, work, n_stages_to, mu, radius, zonals, degree, rotation_rate,
               drag_model, inv_ballistic, atm_h0, atm_rho0, atm_scale):
    """Stages 1 .. N_STAGES - 1 of one DOP853 step of size h from (t, y), K[0] = f."""
    n = y.shape[0]
    for j in range(n):
        K[0, j] = f[j]
    for s in range(1, n_stages_to):
        for j in range(n):
            acc = 0.0
            for q in range(s):
                acc += K[q, j] * A[s, q]
            work[j] = y[j] + acc * h
        rhs(t + C[s] * h, work, K[s], mu, radius, zonals, degree, rotation_rate, drag_model,
            inv_ballistic, atm_h0, atm_rho0, atm_scale)


@njit(cache=True)
def dop853_step(t, y, f, h, y_new, f_new, K, work, mu, radius, zonals, degree,
                rotation_rate, drag_model, inv_ballistic, atm_h0, atm_rho0, atm_scale):
    """One DOP853 step without error control: y_new = y(t + h), f_new = f(t + h, y_new)."""
    _rk_stages(t, y, f, h, K, work, N_STAGES, mu, radius, zonals, degree, rotation_rate,
               drag_model, inv_ballistic, atm_h0, atm_rho0, atm_scale)
    n = y.shape[0]
    for j in range(n):
        acc = 0.0
        for q in range(N_STAGES):
            acc += K[q, j] * B[q]
        y_new[j] = y[j] + h * acc
    rhs(t + h, y_new, f_new, mu, radius, zonals, degree, rotation_rate, drag_model,
        inv_ballistic, atm_h0, atm_rho0, atm_scale)
    for j in range(n):
        K[N_STAGES, j] = f_new[j]


@njit(cache=True)
def _error_norm(K, h, scale):
    """Hairer's combined error estimate of DOP853 (as scipy's ``_estimate_error_norm``)."""
    n = K.shape[1]
    err5_2 = 0.0
    err3_2 = 0.0
    for j in range(n):
        e5 = 0.0
        e3 = 0.0
        for q in range(N_STAGES + 1):
            e5 += K[q, j] * E5[q]
            e3 += K[q, j] * E3[q]
        e5 /= scale[j]
        e3 /= scale[j]
        err5_2 += e5 * e5
        err3_2 += e3 * e3
    if err5_2 == 0.0 and err3_2 == 0.0:
        return 0.0
    return abs(h) * err5_2 / math.sqrt((err5_2 + 0.01 * err3_2) * n)


@njit(cache=True)
def _dense_coefficients(t, y, y_new, f, f_new, h, K, F, work, mu, radius, zonals, degree,
                        rotation_rate, drag_model, inv_ballistic, atm_h0, atm_rho0,
                        atm_scale):
    """The 7 coefficient vectors F of the dense output of the step (t, y) -> (t + h, y_new).

    Three extra stages (Hairer's ``CONTD8``); the layout of F is scipy's ``Dop853DenseOutput``.
    """
    n = y.shape[0]
    for e in range(A_EXTRA.shape[0]):
        s = N_STAGES + 1 + e
        for j in range(n):
            acc = 0.0
            for q in range(s):
                acc += K[q, j] * A_EXTRA[e, q]
            work[j] = y[j] + acc * h
        rhs(t + C_EXTRA[e] * h, work, K[s], mu, radius, zonals, degree, rotation_rate,
            drag_model, inv_ballistic, atm_h0, atm_rho0, atm_scale)
    for j in range(n):
        delta = y_new[j] - y[j]
        F[0, j] = delta
        F[1, j] = h * f[j] - delta
        F[2, j] = 2.0 * delta - h * (f_new[j] + f[j])
        for row in range(D.shape[0]):
            acc = 0.0
            for q in range(N_STAGES_EXTENDED):
                acc += D[row, q] * K[q, j]
            F[3 + row, j] = h * acc


@njit(cache=True)
def dense_eval(t_start, h, y_start, F, t, out):
    """Dense output of a step at time t (t_start <= t <= t_start + h) into ``out``."""
    x = (t - t_start) / h
    n = y_start.shape[0]
    for j in range(n):
        acc = 0.0
        for i in range(INTERPOLATOR_POWER):
            acc += F[INTERPOLATOR_POWER - 1 - i, j]
            if i % 2 == 0:
                acc *= x
            else:
                acc *= 1.0 - x
        out[j] = acc + y_start[j]


@njit(cache=True)
def _below_surface(y, radius):
    for k in range(y.shape[0] // 6):
        o = 6 * k
        if y[o] ** 2 + y[o + 1] ** 2 + y[o + 2] ** 2 < radius * radius:
            return k
    return -1


@njit(cache=True)
def advance_kernel(scalars, y_c, f_c, y_p, f_p, F, K, work, work2, scale, t_end, t_out, out,
                   y_end, rtol, mu, radius, zonals, degree, rotation_rate, drag_model,
                   inv_ballistic, atm_h0, atm_rho0, atm_scale):
    """Integrate until a computed step reaches or crosses ``t_end``; fill outputs on the way.

    The committed point (``scalars[T_COMMITTED]``, ``y_c``, ``f_c``) and the pending step
    (``y_p``, ``f_p``, dense coefficients ``F``) persist between calls, so the step sequence
    never depends on where the caller splits the time span. Each output time of ``t_out``
    (sorted, > the committed time) is evaluated with the dense output of the step whose
    interval (t_old, t_new] contains it; ``y_end`` gets the state at ``t_end`` the same way.

    Returns (status, index): status ``OK``, ``STEP_TOO_SMALL`` or ``BELOW_SURFACE``; index is
    the number of outputs written (or the spacecraft index for ``BELOW_SURFACE``).
    """
    n_out = t_out.shape[0]
    i_out = 0
    while True:
        if scalars[HAS_PENDING] != 0.0:
            t_c = scalars[T_COMMITTED]
            t_p = scalars[T_PENDING]
            h = t_p - t_c
            while i_out < n_out and t_out[i_out] <= t_p:
                dense_eval(t_c, h, y_c, F, t_out[i_out], out[i_out])
                i_out += 1
            if t_end <= t_p:
                dense_eval(t_c, h, y_c, F, t_end, y_end)
                return OK, i_out
            # Commit the pending step and continue from its end point.
            y_c[:] = y_p
            f_c[:] = f_p
            scalars[T_COMMITTED] = t_p
            scalars[HAS_PENDING] = 0.0
        t_c = scalars[T_COMMITTED]
        h_abs = scalars[H_NEXT]
        if h_abs <= 0.0:
            h_abs = _initial_step(t_c, y_c, f_c, rtol, work, work2, scale, mu, radius, zonals,
                                  degree, rotation_rate, drag_model, inv_ballistic, atm_h0,
                                  atm_rho0, atm_scale)
            scalars[N_RHS] += 1.0
        min_step = 10.0 * abs(np.nextafter(t_c, np.inf) - t_c)
        rejected = False
        while True:
            if h_abs < min_step:
                return STEP_TOO_SMALL, i_out
            t_new = t_c + h_abs
            h = t_new - t_c
            dop853_step(t_c, y_c, f_c, h, y_p, f_p, K, work, mu, radius, zonals, degree,
                        rotation_rate, drag_model, inv_ballistic, atm_h0, atm_rho0, atm_scale)
            scalars[N_RHS] += N_STAGES
            _error_scale(y_c, y_p, rtol, scale)
            err = _error_norm(K, h, scale)
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                scalars[H_NEXT] = h_abs * factor
                scalars[N_ACCEPTED] += 1.0
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)
            rejected = True
            scalars[N_REJECTED] += 1.0
        fallen = _below_surface(y_p, radius)
        if fallen >= 0:
            return BELOW_SURFACE, fallen
        _dense_coefficients(t_c, y_c, y_p, f_c, f_p, h, K, F, work, mu, radius, zonals, degree,
                            rotation_rate, drag_model, inv_ballistic, atm_h0, atm_rho0,
                            atm_scale)
        scalars[N_RHS] += A_EXTRA.shape[0]
        scalars[T_PENDING] = t_new
        scalars[HAS_PENDING] = 1.0
