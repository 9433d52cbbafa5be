"""Clamped-free Euler-Bernoulli strip, finite elements reduced to its lowest bending modes.

The emulator's "real world". Written independently of ``vplus_bridge`` (no imports from it).

Frame: x along the strip from the clamp (the gripper's edge) to the tip, deflection w along d.
The clamp translates by ``u(t)`` along d (m) and rotates by ``theta(t)`` about a = b x d (rad,
positive moves the tip toward +d). Absolute deflection: ``u + x theta + w(x, t)``.

Discretisation: ``elements`` Hermite-cubic beam elements (consistent mass), clamped at node 0,
reduced to the ``modes`` lowest mass-normalised modes with modal damping ``zeta``. The base
motion loads the free DOFs through their own mass and through the consistent-mass coupling to
the clamp node: ``M_ff w'' + K w = -(M_ff r + M_fc e) a_base``. Each mode is
advanced with its exact discrete-time transition; the base acceleration is held over a step
(evaluated by the caller, ideally at the step's midpoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import eigh

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class StripProperties:
    """A uniform strip: free length (m), mass per length (kg/m), bending stiffness (N m^2)."""

    free_length_m: float
    mass_per_length_kg_m: float
    bending_stiffness_nm2: float


def element_matrices(length_m: float, rho_a: float, ei: float) -> tuple[FloatArray, FloatArray]:
    """Consistent mass and stiffness of one Hermite beam element, DOFs (w1, w1', w2, w2')."""
    h = length_m
    k = (
        ei
        / h**3
        * np.array(
            [
                [12, 6 * h, -12, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12, -6 * h, 12, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
    )
    m = (
        rho_a
        * h
        / 420.0
        * np.array(
            [
                [156, 22 * h, 54, -13 * h],
                [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                [54, 13 * h, 156, -22 * h],
                [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
            ]
        )
    )
    return m, k


def assemble(props: StripProperties, elements: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Global (M, K) with the clamp's two DOFs removed, the free-to-clamp mass coupling
    ``M_fc`` (free DOFs x clamp DOFs w0, w0') and the node positions (m)."""
    h = props.free_length_m / elements
    n = 2 * (elements + 1)
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    me, ke = element_matrices(h, props.mass_per_length_kg_m, props.bending_stiffness_nm2)
    for e in range(elements):
        sl = slice(2 * e, 2 * e + 4)
        M[sl, sl] += me
        K[sl, sl] += ke
    x = np.linspace(0.0, props.free_length_m, elements + 1)
    return M[2:, 2:], K[2:, 2:], M[2:, :2], x


class StripBeam:
    """Modal model of the free part of a clamped strip; see the module docstring.

    Lifecycle: ``reset()`` (optionally from a static tip deflection), then ``step(dt, acc_u,
    acc_theta)`` repeatedly; read ``tip_deflection_m``, ``load_on_clamp()``.
    """

    def __init__(
        self,
        props: StripProperties,
        damping_ratios: FloatArray | list[float],
        elements: int = 24,
        modes: int = 6,
    ) -> None:
        self.props = props
        M, K, M_fc, x = assemble(props, elements)
        self.node_x = x
        lam, vec = eigh(K, M, subset_by_index=[0, modes - 1])
        self.omega_n = np.sqrt(lam)  # rad/s
        self.shapes = vec  # mass-normalised: vec.T M vec = I
        zeta = np.broadcast_to(np.asarray(damping_ratios, dtype=float), (modes,)).copy()
        self.zeta = zeta
        # Influence vectors of a unit base translation / rotation on the free DOFs.
        r_u = np.zeros(M.shape[0])
        r_u[0::2] = 1.0
        r_t = np.zeros(M.shape[0])
        r_t[0::2] = x[1:]
        r_t[1::2] = 1.0
        # Modal participations of a clamp translation / rotation (kg^0.5). The clamp node moves
        # with the base, and the consistent mass couples it to its neighbour: M_fc is part of it.
        self.part_u = vec.T @ (M @ r_u + M_fc @ np.array([1.0, 0.0]))
        self.part_t = vec.T @ (M @ r_t + M_fc @ np.array([0.0, 1.0]))
        self.tip_shape = vec[-2, :]
        self._M, self._K = M, K
        self._r_u, self._r_t = r_u, r_t
        L, mu = props.free_length_m, props.mass_per_length_kg_m
        self.mass_kg = mu * L
        self.first_moment_kg_m = mu * L * L / 2.0
        self.inertia_kg_m2 = mu * L**3 / 3.0
        self._dt = -1.0
        self.eta = np.zeros(modes)
        self.eta_dot = np.zeros(modes)
        self.eta_ddot = np.zeros(modes)
        self.acc_u = 0.0
        self.acc_theta = 0.0

    @property
    def modes(self) -> int:
        return self.omega_n.size

    @property
    def damped_omega(self) -> FloatArray:
        return self.omega_n * np.sqrt(1.0 - self.zeta**2)

    def static_tip_load_shape(self) -> FloatArray:
        """Nodal deflection under a unit tip load (m/N) from the full FE model."""
        f = np.zeros(self._K.shape[0])
        f[-2] = 1.0
        return np.asarray(np.linalg.solve(self._K, f), dtype=float)

    def reset(self, tip_deflection_m: float = 0.0) -> None:
        """At rest, or released from the static shape of a tip load giving ``tip_deflection_m``."""
        shape = self.static_tip_load_shape()
        w0 = shape * (tip_deflection_m / shape[-2]) if tip_deflection_m else np.zeros_like(shape)
        self.eta = self.shapes.T @ self._M @ w0
        self.eta_dot = np.zeros(self.modes)
        self.eta_ddot = -(self.omega_n**2) * self.eta
        self.acc_u = self.acc_theta = 0.0

    def _discretise(self, dt: float) -> None:
        w0, z = self.omega_n, self.zeta
        a = z * w0
        wd = w0 * np.sqrt(1.0 - z**2)
        env = np.exp(-a * dt)
        c, s = np.cos(wd * dt), np.sin(wd * dt)
        self._a11 = env * (c + a / wd * s)
        self._a12 = env * s / wd
        self._a21 = -env * w0**2 / wd * s
        self._a22 = env * (c - a / wd * s)
        self._dt = dt

    def step(self, dt: float, acc_u: float, acc_theta: float) -> None:
        """Advance by ``dt`` with the clamp accelerations held (m/s^2, rad/s^2)."""
        if dt != self._dt:
            self._discretise(dt)
        force = -(self.part_u * acc_u + self.part_t * acc_theta)  # modal load per unit mass
        x_ss = force / self.omega_n**2
        e = self.eta - x_ss
        self.eta = self._a11 * e + self._a12 * self.eta_dot + x_ss
        self.eta_dot = self._a21 * e + self._a22 * self.eta_dot
        self.acc_u, self.acc_theta = acc_u, acc_theta
        self.eta_ddot = force - 2.0 * self.zeta * self.omega_n * self.eta_dot - self.omega_n**2 * self.eta

    def step_block(self, n: int, dt: float, acc_u: float, acc_theta: float) -> tuple[FloatArray, FloatArray]:
        """``n`` steps with the same held accelerations; returns (tip deflections (n,), modal
        accelerations (n, modes)) after each step. Same result as ``n`` calls of ``step``."""
        if dt != self._dt:
            self._discretise(dt)
        force = -(self.part_u * acc_u + self.part_t * acc_theta)
        x_ss = force / self.omega_n**2
        e, v = self.eta - x_ss, self.eta_dot
        es, vs = np.empty((n, self.modes)), np.empty((n, self.modes))
        for k in range(n):
            e, v = self._a11 * e + self._a12 * v, self._a21 * e + self._a22 * v
            es[k], vs[k] = e, v
        etas = es + x_ss
        acc = force - 2.0 * self.zeta * self.omega_n * vs - self.omega_n**2 * etas
        self.eta, self.eta_dot, self.eta_ddot = etas[-1].copy(), vs[-1].copy(), acc[-1].copy()
        self.acc_u, self.acc_theta = acc_u, acc_theta
        return etas @ self.tip_shape, acc

    def elastic_load(self, eta_ddot: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The part of the clamp load due to bending alone (force along d, moment about a), per row."""
        return -(eta_ddot @ self.part_u), -(eta_ddot @ self.part_t)

    def mode_amplitudes_m(self) -> FloatArray:
        """Present tip envelope of each mode (m), from its state: sqrt(eta^2 + ((eta' + zeta w eta) / w_d)^2)."""
        decay = self.zeta * self.omega_n
        return np.asarray(
            np.abs(self.tip_shape)
            * np.hypot(self.eta, (self.eta_dot + decay * self.eta) / self.damped_omega),
            dtype=float,
        )

    @property
    def tip_deflection_m(self) -> float:
        """Tip deflection relative to the clamp's rigid-body line (m, +d)."""
        return float(self.tip_shape @ self.eta)

    def deflection_m(self) -> FloatArray:
        """Nodal deflections relative to the clamp line at ``node_x`` (m), clamp included."""
        w = self.shapes[0::2, :] @ self.eta
        return np.concatenate([[0.0], w])

    def load_on_clamp(self) -> tuple[float, float]:
        """(force along d, N; moment about a at the clamp, N m) the free part applies to the clamp.

        Minus the rate of change of the strip's momentum and of its angular momentum about the
        clamp point: the clamp is the only in-plane load on the free part.
        """
        acc_rel_u = float(self.part_u @ self.eta_ddot)
        acc_rel_t = float(self.part_t @ self.eta_ddot)
        force = -(self.mass_kg * self.acc_u + self.first_moment_kg_m * self.acc_theta + acc_rel_u)
        moment = -(self.first_moment_kg_m * self.acc_u + self.inertia_kg_m2 * self.acc_theta + acc_rel_t)
        return force, moment

    def energy_j(self, vel_u: float = 0.0, vel_theta: float = 0.0) -> float:
        """Kinetic + strain energy of the free part with the clamp moving at the given rates (J)."""
        w = self.shapes @ self.eta
        wd = self.shapes @ self.eta_dot
        v = wd + self._r_u * vel_u + self._r_t * vel_theta
        return float(0.5 * v @ self._M @ v + 0.5 * w @ self._K @ w)


def decay_damping_ratio(
    omega_rad_s: float, from_fraction: float, to_fraction: float, seconds: float
) -> float:
    """Damping ratio for which a free decay falls from one amplitude to another in ``seconds``."""
    return math.log(from_fraction / to_fraction) / (omega_rad_s * seconds)
