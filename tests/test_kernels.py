"""The compiled kernels against independent numpy/scipy computations of the same quantities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from vplus_bridge.core.fit_kernels import levenberg_marquardt, projection_grid, residual_sums
from vplus_bridge.core.signal_kernels import legendre_trend

KERNEL_TOL = 1e-9  # relative: the same arithmetic in another order
LM_TOL = 1e-6  # relative: two optimisers converging to the same minimum
RNG = np.random.default_rng(7)


def _model(p: np.ndarray, tau: np.ndarray) -> np.ndarray:
    y = np.full_like(tau, p[0])
    for m in range((p.size - 1) // 4):
        a, b, alpha, omega = p[1 + 4 * m : 5 + 4 * m]
        y += np.exp(-alpha * tau) * (a * np.cos(omega * tau) + b * np.sin(omega * tau))
    return y


def _window(uniform: bool) -> np.ndarray:
    if uniform:
        return -0.013 * np.arange(160)[::-1]
    return np.sort(RNG.uniform(-2.0, 0.0, 160))


TRUE = np.array([0.1, 0.8, -0.3, 0.05, 10.6, 0.08, 0.02, 0.3, 66.0])


@pytest.mark.parametrize("uniform", [True, False])
def test_levenberg_marquardt_agrees_with_scipy(uniform: bool) -> None:
    tau = _window(uniform)
    y = _model(TRUE, tau) + RNG.normal(0.0, 0.01, tau.size)
    start = TRUE * np.array([1, 0.9, 1.2, 0.0, 1.02, 1.3, 0.7, 0.5, 0.995])
    p, r, nfev, jtj = levenberg_marquardt(start, tau, y, 2, 100, 1e-12)
    ref = least_squares(lambda q: _model(q, tau) - y, start, method="lm", xtol=1e-14, ftol=1e-14)
    assert p == pytest.approx(ref.x, rel=LM_TOL, abs=1e-9)
    assert r == pytest.approx(y - _model(p, tau), abs=1e-12)
    jac = ref.jac  # d model / d p at the optimum, by scipy's finite differences
    assert jtj == pytest.approx(jac.T @ jac, rel=1e-4, abs=1e-6)
    assert 1 < nfev < 100


@pytest.mark.parametrize("uniform", [True, False])
def test_residual_sums(uniform: bool) -> None:
    tau = _window(uniform)
    y = _model(TRUE, tau) + RNG.normal(0.0, 0.01, tau.size)
    rss, tss = residual_sums(TRUE, tau, y, 2, uniform)
    assert rss == pytest.approx(float(np.sum((y - _model(TRUE, tau)) ** 2)), rel=KERNEL_TOL)
    assert tss == pytest.approx(float(np.sum((y - y.mean()) ** 2)), rel=KERNEL_TOL)


@pytest.mark.parametrize(("uniform", "with_offset"), [(True, True), (True, False), (False, True)])
def test_projection_grid_is_the_least_squares_fit_at_each_frequency(uniform: bool, with_offset: bool) -> None:
    tau = _window(uniform)
    y = 0.4 + np.cos(9.0 * tau + 0.3) + RNG.normal(0.0, 0.05, tau.size)
    omegas = np.linspace(5.0, 15.0, 7)
    rss, a, b, c_mean, s_mean = projection_grid(tau, y, omegas, with_offset, uniform)
    for j, w in enumerate(omegas):
        cols = [np.cos(w * tau), np.sin(w * tau)] + ([np.ones_like(tau)] if with_offset else [])
        basis = np.column_stack(cols)
        coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
        assert (a[j], b[j]) == pytest.approx(tuple(coef[:2]), rel=KERNEL_TOL, abs=1e-12)
        assert rss[j] == pytest.approx(float(np.sum((y - basis @ coef) ** 2)), rel=1e-8)
        if with_offset:
            offset = y.mean() - a[j] * c_mean[j] - b[j] * s_mean[j]
            assert offset == pytest.approx(coef[2], rel=KERNEL_TOL, abs=1e-12)


def test_legendre_trend() -> None:
    tau = np.sort(RNG.uniform(-2.0, 0.0, 300))
    resid = 0.3 * tau**2 - 0.1 * tau + RNG.normal(0.0, 0.05, tau.size)
    x = 2.0 * (tau - tau[0]) / (tau[-1] - tau[0]) - 1.0
    basis = np.vstack([np.ones_like(x), x, 1.5 * x * x - 0.5])
    c = np.linalg.solve(basis @ basis.T, basis @ resid)
    trend = c[1] * basis[1] + c[2] * basis[2]
    peak, noise = legendre_trend(tau, resid)
    assert peak == pytest.approx(float(np.max(np.abs(trend))), rel=KERNEL_TOL)
    assert noise == pytest.approx(float(np.std(resid - c[0] - trend)), rel=KERNEL_TOL)
