"""The fit's inner loops, compiled with numba: the projection grid and Levenberg-Marquardt.

Model, parameters ``p = [offset, (a, b, alpha, omega) * modes]``, times ``tau`` (s):

    y = offset + sum_m exp(-alpha_m tau) (a_m cos(omega_m tau) + b_m sin(omega_m tau))

The problems are tiny (<= 9 parameters, a few hundred points) and sit on the planner's latency
path: written with numpy, the interpreter's overhead of some thirty array calls per iteration
was the whole cost. Compiled, one pass over the samples builds ``J^T J``, ``J^T r`` and the
cost at once (the Jacobian is never stored) and the damped normal equations are solved by a
Cholesky factorisation: seven times faster than the numpy version it replaced, to 1e-13 the
same answer. ``cache=True`` keeps the machine code next to this file (or in
``NUMBA_CACHE_DIR``): only the first run on a machine compiles (about 2 s).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _normal_equations(p, tau, y, modes, jtj, g, r):  # type: ignore[no-untyped-def]
    """Fill J^T J, J^T r and r = y - model at p; return the cost |r|^2."""
    k = 1 + 4 * modes
    for a in range(k):
        g[a] = 0.0
        for b in range(k):
            jtj[a, b] = 0.0
    row = np.empty(k)
    cost = 0.0
    for i in range(tau.size):
        t = tau[i]
        m = p[0]
        row[0] = 1.0
        for j in range(modes):
            a_, b_, al, om = p[1 + 4 * j], p[2 + 4 * j], p[3 + 4 * j], p[4 + 4 * j]
            env = math.exp(-al * t)
            ec = env * math.cos(om * t)
            es = env * math.sin(om * t)
            osc = a_ * ec + b_ * es
            m += osc
            row[1 + 4 * j] = ec
            row[2 + 4 * j] = es
            row[3 + 4 * j] = -t * osc
            row[4 + 4 * j] = t * (b_ * ec - a_ * es)
        ri = y[i] - m
        r[i] = ri
        cost += ri * ri
        for a in range(k):
            ra = row[a]
            g[a] += ra * ri
            for b in range(a + 1):
                jtj[a, b] += ra * row[b]
    for a in range(k):
        for b in range(a):
            jtj[b, a] = jtj[a, b]
    return cost


@njit(cache=True)
def _cholesky_solve(a, rhs, out):  # type: ignore[no-untyped-def]
    """Solve a x = rhs for symmetric positive definite a (k <= 9); False if not positive."""
    k = a.shape[0]
    L = np.zeros((k, k))
    for i in range(k):
        for j in range(i + 1):
            s = a[i, j]
            for q in range(j):
                s -= L[i, q] * L[j, q]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    z = np.empty(k)
    for i in range(k):
        s = rhs[i]
        for q in range(i):
            s -= L[i, q] * z[q]
        z[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):
        s = z[i]
        for q in range(i + 1, k):
            s -= L[q, i] * out[q]
        out[i] = s / L[i, i]
    return True


@njit(cache=True)
def levenberg_marquardt(p0, tau, y, modes, max_iter, rel_tol):  # type: ignore[no-untyped-def]
    """Fit from ``p0``: ``(p, r = y - model, evaluations, J^T J at p)``.

    Marquardt's diagonal scaling; a trial step with a non-finite or larger cost is refused and
    the damping raised. It stops when a step gains, or the linearised model predicts it would
    gain, less than ``rel_tol`` of the cost, or moves every parameter by less than ``rel_tol``
    of itself.
    """
    k = 1 + 4 * modes
    p = p0.copy()
    jtj = np.empty((k, k))
    g = np.empty(k)
    r = np.empty(tau.size)
    cost = _normal_equations(p, tau, y, modes, jtj, g, r)
    nfev = 1
    lam = 1e-3
    p_new = np.empty(k)
    jtj_new = np.empty((k, k))
    g_new = np.empty(k)
    r_new = np.empty(tau.size)
    a = np.empty((k, k))
    dp = np.empty(k)
    if not math.isfinite(cost):
        return p, r, nfev, jtj
    for _ in range(max_iter):
        improved = False
        converged = False
        while lam < 1e12:
            for i in range(k):
                for j in range(k):
                    a[i, j] = jtj[i, j]
                d = jtj[i, i] if jtj[i, i] != 0.0 else 1.0
                a[i, i] += lam * d
            if not _cholesky_solve(a, g, dp):
                lam *= 10.0
                continue
            pred = 0.0
            for i in range(k):
                s = 0.0
                for j in range(k):
                    s += jtj[i, j] * dp[j]
                pred += 2.0 * g[i] * dp[i] - dp[i] * s
            if 0.0 <= pred <= rel_tol * cost:
                converged = True
                break
            for i in range(k):
                p_new[i] = p[i] + dp[i]
            c_new = _normal_equations(p_new, tau, y, modes, jtj_new, g_new, r_new)
            nfev += 1
            if c_new <= cost and math.isfinite(c_new):
                step = 0.0
                for i in range(k):
                    step = max(step, abs(dp[i]) / (abs(p_new[i]) + 1e-12))
                converged = cost - c_new <= rel_tol * cost or step <= rel_tol
                p, p_new = p_new, p
                jtj, jtj_new = jtj_new, jtj
                g, g_new = g_new, g
                r, r_new = r_new, r
                cost = c_new
                lam = max(lam / 10.0, 1e-12)
                improved = True
                break
            lam *= 10.0
        if converged or not improved:
            break
    return p, r, nfev, jtj


@njit(cache=True)
def projection_grid(tau, y, omegas, with_offset, uniform):  # type: ignore[no-untyped-def]
    """Variable projection of ``y`` on ``[1,] cos(w tau), sin(w tau)`` for each trial ``w``.

    Returns ``(rss, a, b, mean_cos, mean_sin)`` per trial frequency: the residual sum of
    squares of the exact least-squares fit and its cosine and sine coefficients; with the
    offset, the columns are centred (which projects it out exactly) and the offset is
    ``mean(y) - a mean_cos - b mean_sin``. ``uniform`` times step the rotation
    ``exp(i w dt)`` instead of evaluating cos and sin at every sample.
    """
    n, g = tau.size, omegas.size
    rss = np.empty(g)
    ca = np.empty(g)
    cb = np.empty(g)
    c_mean = np.zeros(g)
    s_mean = np.zeros(g)
    y_mean = 0.0
    if with_offset:
        for i in range(n):
            y_mean += y[i]
        y_mean /= n
    yy = 0.0
    for i in range(n):
        yy += (y[i] - y_mean) ** 2
    dt = (tau[n - 1] - tau[0]) / (n - 1) if n > 1 else 0.0
    for j in range(g):
        w = omegas[j]
        sc = ss_ = scc = sss = scs = syc = sys_ = 0.0
        c, s = math.cos(w * tau[0]), math.sin(w * tau[0])
        rc, rs = math.cos(w * dt), math.sin(w * dt)
        for i in range(n):
            if not uniform and i > 0:
                c, s = math.cos(w * tau[i]), math.sin(w * tau[i])
            yi = y[i] - y_mean
            sc += c
            ss_ += s
            scc += c * c
            sss += s * s
            scs += c * s
            syc += c * yi
            sys_ += s * yi
            if uniform:
                c, s = c * rc - s * rs, s * rc + c * rs
        if with_offset:  # centred sums: subtract the means' contributions
            mc, ms = sc / n, ss_ / n
            scc -= n * mc * mc
            sss -= n * ms * ms
            scs -= n * mc * ms
            c_mean[j], s_mean[j] = mc, ms
        det = scc * sss - scs * scs + 1e-12 * (scc + sss) ** 2
        a = (sss * syc - scs * sys_) / det
        b = (scc * sys_ - scs * syc) / det
        ca[j], cb[j] = a, b
        rss[j] = yy - (a * syc + b * sys_)
    return rss, ca, cb, c_mean, s_mean


@njit(cache=True)
def residual_sums(p, tau, y, modes, uniform):  # type: ignore[no-untyped-def]
    """``(sum (y - model)^2, sum (y - mean y)^2)`` over every sample.

    ``uniform`` times step each mode's ``exp(s dt)`` instead of evaluating exp, cos and sin at
    every sample (rounding grows like ``len(tau) * 1e-16``).
    """
    n = tau.size
    mean = 0.0
    for i in range(n):
        mean += y[i]
    mean /= n
    zr = np.empty(modes)
    zi = np.empty(modes)
    rr = np.empty(modes)
    ri = np.empty(modes)
    dt = (tau[n - 1] - tau[0]) / (n - 1) if n > 1 else 0.0
    for j in range(modes):
        al, om = p[3 + 4 * j], p[4 + 4 * j]
        env = math.exp(-al * tau[0])
        zr[j], zi[j] = env * math.cos(om * tau[0]), env * math.sin(om * tau[0])
        step = math.exp(-al * dt)
        rr[j], ri[j] = step * math.cos(om * dt), step * math.sin(om * dt)
    rss = 0.0
    tss = 0.0
    for i in range(n):
        m = p[0]
        for j in range(modes):
            if not uniform and i > 0:
                al, om = p[3 + 4 * j], p[4 + 4 * j]
                env = math.exp(-al * tau[i])
                zr[j], zi[j] = env * math.cos(om * tau[i]), env * math.sin(om * tau[i])
            m += p[1 + 4 * j] * zr[j] + p[2 + 4 * j] * zi[j]
            if uniform:
                zr[j], zi[j] = zr[j] * rr[j] - zi[j] * ri[j], zi[j] * rr[j] + zr[j] * ri[j]
        d = y[i] - m
        rss += d * d
        tss += (y[i] - mean) ** 2
    return rss, tss
