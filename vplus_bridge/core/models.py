"""Mappings of a DLO onto the 1-DOF oscillator (seed Section 4, and the cantilever model).

Every model is a single coordinate ``q`` obeying

    q'' + 2 alpha q' + wn^2 q = -gamma_u u'' - gamma_theta theta''

for a clamp translation ``u`` along the deflection axis d (m) and a clamp rotation ``theta``
about a = b x d (rad), and producing the signals ``M = wn^2 s_moment q`` (moment about a at the
clamp, N m) and ``F = wn^2 s_force q`` (force along d, N). It is fixed by three integrals over
the moving part: the modal mass ``mass = int rho A phi^2``, ``s_force = int rho A phi`` and
``s_moment = int rho A x phi`` (x from the clamp), with ``gamma_u = s_force / mass`` and
``gamma_theta = s_moment / mass``.

- ``translational``: point mass m at L/2, ``q`` its displacement (m): mass = s_force = m,
  s_moment = m L / 2 (so F = M / (L/2), as in the seed).
- ``rotational``: rigid beam of mass m and length L on a torsion spring at the clamp, ``q`` its
  angle (rad): mass = s_moment = m L^2 / 3, s_force = m L / 2.
- ``cantilever``: first bending mode of a uniform clamped-free strip over the free length
  ``L - grip`` with the free mass, ``phi`` scaled to 1 at the tip, so ``q`` is the tip
  deflection (m). No correction factor: the participations come from the mode itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from vplus_bridge.core.errors import DampingError

#: beta_n L of a clamped-free beam: first and second bending modes.
BETA1_L = 1.8751040687119611
BETA2_L = 4.6940911329741745
#: omega2 / omega1 of a uniform cantilever.
CANTILEVER_OMEGA_RATIO = (BETA2_L / BETA1_L) ** 2

MODELS = ("cantilever", "rotational", "translational")


@dataclass(frozen=True)
class ModalModel:
    """One coordinate of the DLO; see the module docstring for the meaning of the integrals."""

    name: str
    unit: str
    mass: float
    s_force: float
    s_moment: float

    @property
    def gamma_u(self) -> float:
        return self.s_force / self.mass

    @property
    def gamma_theta(self) -> float:
        return self.s_moment / self.mass

    def gamma(self, motion_kind: str) -> float:
        return self.gamma_u if motion_kind == "translation" else self.gamma_theta

    def signal_gain(self, signal: str) -> float:
        """``s_moment`` or ``s_force``: the signal is ``wn^2 * gain * q``."""
        return self.s_moment if signal == "moment" else self.s_force

    def stiffness(self, wn_sq: float) -> float:
        """Modal stiffness ``mass * wn^2`` (N/m for a length coordinate, N m/rad for an angle)."""
        return self.mass * wn_sq


@lru_cache(maxsize=8)
def _unit_cantilever_integrals(bl: float = BETA1_L) -> tuple[float, float, float]:
    """``(int phi^2, int phi, int x phi)`` over [0, 1] for the mode ``beta L = bl``, ``phi(1) = 1``."""
    sigma = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
    x, w = np.polynomial.legendre.leggauss(64)
    x = 0.5 * (x + 1.0)
    w = 0.5 * w
    phi = np.cosh(bl * x) - np.cos(bl * x) - sigma * (np.sinh(bl * x) - np.sin(bl * x))
    tip = math.cosh(bl) - math.cos(bl) - sigma * (math.sinh(bl) - math.sin(bl))
    phi = phi / tip
    return float(w @ phi**2), float(w @ phi), float(w @ (x * phi))


def build_model(name: str, length_m: float, mass_kg: float, grip_length_m: float) -> ModalModel:
    """The model ``name`` for a uniform strip of total length ``L`` and mass ``m``."""
    if name not in MODELS:
        raise DampingError("model", f"unknown model {name!r}; one of {', '.join(MODELS)}")
    if not (0.01 <= length_m <= 10.0):
        raise DampingError("workpiece.length_m", "must be between 0.01 and 10 m")
    if not (1e-4 <= mass_kg <= 50.0):
        raise DampingError("workpiece.mass_kg", "must be between 0.0001 and 50 kg")
    if not (0.0 <= grip_length_m < 0.5 * length_m):
        raise DampingError("workpiece.grip_length_m", "must be >= 0 and less than half the length")
    L, m = length_m, mass_kg
    if name == "translational":
        return ModalModel(name, "m", m, m, m * L / 2.0)
    if name == "rotational":
        return ModalModel(name, "rad", m * L * L / 3.0, m * L / 2.0, m * L * L / 3.0)
    return _cantilever_mode(L, m, grip_length_m, BETA1_L, name)


def _cantilever_mode(L: float, m: float, grip: float, bl: float, name: str) -> ModalModel:
    free = L - grip
    rho_a = m / L
    i_phi2, i_phi, i_xphi = _unit_cantilever_integrals(bl)
    return ModalModel(name, "m", rho_a * free * i_phi2, rho_a * free * i_phi, rho_a * free**2 * i_xphi)


def cantilever_second_mode(length_m: float, mass_kg: float, grip_length_m: float) -> ModalModel:
    """The second bending mode of the same strip (``q`` its tip deflection, m)."""
    return _cantilever_mode(length_m, mass_kg, grip_length_m, BETA2_L, "cantilever-mode2")


def default_motion_kind(model: str) -> str:
    """The seed's pairing: rotation for ``rotational``, translation otherwise."""
    return "rotation" if model == "rotational" else "translation"
