"""The emulated robot cell: FE strip + JR3 sensor + V+ controller on one deterministic clock.

Lifecycle: ``Cell(scenario)`` (or ``reset(scenario)``), then ``advance(seconds)``; a cell is a
context manager. The clock is simulated: ``advance`` runs as fast as it can unless a
``realtime`` factor is set (1.0 = wall-clock speed). Per 1 ms physics block: the controller
ticks on its trajectory cycle and whenever a motion ends; the robot's joints give the clamp's
kinematics (5-point finite differences of the forward kinematics); the strip's modal model
advances 8 sensor samples with the clamp's acceleration along d and about a held; the load on
the sensor (rigid tool, held part and strip, plus the strip's bending) goes through the JR3
model at 8 kHz.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emulator.controller import kinematics as kin
from emulator.controller.controller import Controller
from emulator.physics.beam import StripBeam
from emulator.scenario import Scenario
from emulator.sensor.jr3 import JR3Config, JR3Sensor

FloatArray = NDArray[np.float64]
SENSOR_RATE_HZ = 8000.0
BLOCK = 8  # sensor samples per physics block (1 ms)
FD_STEP_S = 5e-4


def _rpy(rpy_deg: tuple[float, float, float]) -> FloatArray:
    r, p, y = np.radians(rpy_deg)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return np.asarray(Rz @ Ry @ Rx, dtype=float)


@dataclass
class History:
    """Recorded streams (8 kHz sensor, 1 kHz truth), growing lists of arrays."""

    sensor_t: list[FloatArray]
    sensor: list[FloatArray]  # configured filter stage, counts
    raw: list[FloatArray]  # filter 0, counts
    saturated: list[NDArray[np.bool_]]
    truth_t: list[FloatArray]
    tip_m: list[FloatArray]
    clamp_u_m: list[FloatArray]  # clamp displacement along the rest d (m)
    clamp_theta_rad: list[FloatArray]  # clamp rotation about the rest a (rad)
    joints_deg: list[FloatArray]


class Cell:
    def __init__(self, scenario: Scenario | None = None, realtime: float | None = None) -> None:
        self.realtime = realtime
        self.reset(scenario or Scenario())

    def __enter__(self) -> Cell:
        return self

    def __exit__(self, *exc: object) -> None:
        self.history = History(*[[] for _ in range(9)])

    # ---- lifecycle
    def reset(self, scenario: Scenario) -> None:
        self.scenario = sc = scenario
        self._samples = 0  # the clock, in sensor samples (exact)
        self.beam: StripBeam = sc.strip.beam(sc.damping_ratio)
        self.beam.reset(0.0)
        self.b = np.asarray(sc.beam_axis, dtype=float)
        self.d = np.asarray(sc.deflection_axis, dtype=float)
        self.a = np.cross(self.b, self.d)
        self.c = np.asarray(sc.clamp_point_m, dtype=float)
        self.T_fs = np.eye(4)
        self.T_fs[:3, :3] = _rpy(sc.flange_to_sensor_rpy_deg)
        self.T_fs[:3, 3] = sc.flange_to_sensor_xyz_m
        tool_mm = self.T_fs.copy()
        tool_mm[:3, 3] *= 1000.0
        self.controller = Controller(np.asarray(sc.joints_deg, dtype=float), sc.cycle_s, tool_mm)
        self.sensor = JR3Sensor(JR3Config(sc.full_scale, sc.offset, sc.noise_sigma, sc.seed))
        strip = sc.strip
        self._m_free = strip.mass_kg * strip.free_length_m / strip.length_m
        self._m_held = strip.mass_kg - self._m_free
        self._rest_pose = self._sensor_pose(np.asarray(sc.joints_deg, dtype=float))
        self._next_cycle = 0.0
        self.history = History(*[[] for _ in range(9)])
        self._acc = np.zeros(2)
        self._rigid = (np.zeros(3), np.zeros(3), np.zeros(3))  # a_s - g, omega, alpha (sensor frame)
        self.sensor.reset(self._load(np.zeros(1), np.zeros((1, self.beam.modes)))[0])
        self.controller.tick(0.0)

    @property
    def time_s(self) -> float:
        """Simulated time (s), a whole number of sensor samples."""
        return self._samples / SENSOR_RATE_HZ

    def excite_deflection(self, tip_fraction_of_length: float) -> None:
        """Release the strip from the static shape of a tip load (fraction of L, toward +d)."""
        self.beam.reset(tip_fraction_of_length * self.scenario.strip.length_m)

    # ---- kinematics
    def _sensor_pose(self, q_deg: FloatArray) -> FloatArray:
        return np.asarray(kin.forward(np.radians(q_deg)) @ self.T_fs, dtype=float)

    def _kinematics(self, t_mid: float) -> None:
        """Clamp accelerations (along d, about a) and the sensor's rigid motion at ``t_mid``.

        Finite differences of the forward kinematics along the joints' local quadratic
        expansion at ``t_mid`` (exact joint velocity and acceleration from the segment).
        """
        tr = self.controller.trajectory
        seg = tr.current
        if seg is None:
            self._acc[:] = 0.0
            self._rigid = (np.zeros(3), np.zeros(3), np.zeros(3))
            return
        h = FD_STEP_S
        # The segment's own position, velocity and acceleration at t_mid, expanded locally, so
        # that the difference stencil never straddles a segment boundary.
        q0, v0, a0 = (x[0] for x in seg.evaluate(np.array([t_mid])))
        taus = h * np.arange(-2, 3)
        qs = q0 + np.outer(taus, v0) + 0.5 * np.outer(taus**2, a0)
        poses = kin.forward_batch(np.radians(qs)) @ self.T_fs
        R = poses[:, :3, :3]
        p_s = poses[:, :3, 3]
        p_c = np.einsum("nij,j->ni", R, self.c) + p_s

        def omega(i: int, j: int) -> FloatArray:  # world angular velocity between samples i < j
            M = R[j] @ R[i].T
            return np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / 2.0 / (h * (j - i))

        w_mid = omega(1, 3)
        alpha = (omega(2, 4) - omega(0, 2)) / (2 * h)
        acc_c = (p_c[3] - 2 * p_c[2] + p_c[1]) / h**2
        acc_s = (p_s[3] - 2 * p_s[2] + p_s[1]) / h**2
        Rm = R[2]
        self._acc[0] = float(acc_c @ (Rm @ self.d))
        self._acc[1] = float(alpha @ (Rm @ self.a))
        g_world = np.array([0.0, 0.0, -self.scenario.gravity_m_s2])
        self._rigid = (Rm.T @ (acc_s - g_world), Rm.T @ w_mid, Rm.T @ alpha)

    def _load(self, tip: FloatArray, eta_ddot: FloatArray) -> FloatArray:
        """Load on the sensor (N, 6) in the sensor frame for a block of beam states."""
        a_s, w, alpha = self._rigid
        if not np.any(a_s):
            R = self._rest_pose[:3, :3]
            a_s = (
                R.T @ np.array([0.0, 0.0, self.scenario.gravity_m_s2])
                if not self.scenario.calibrated
                else np.zeros(3)
            )
        strip = self.scenario.strip
        Lf = strip.free_length_m
        bodies = [
            (self.scenario.tool_mass_kg, np.asarray(self.scenario.tool_com_m, dtype=float), 0.0),
            (self._m_held, self.c - 0.5 * strip.grip_m * self.b, self._m_held * strip.grip_m**2 / 12.0),
            (self._m_free, self.c + 0.5 * Lf * self.b, self._m_free * Lf**2 / 12.0),
        ]
        if self.scenario.calibrated:  # tared with the tool on: only the strip is weighed
            bodies[0] = (0.0, bodies[0][1], 0.0)
        F = np.zeros(3)
        M = np.zeros(3)
        for m, r, inertia in bodies:
            acc = a_s + np.cross(alpha, r) + np.cross(w, np.cross(w, r))
            f = -m * acc
            F += f
            perp_alpha = alpha - (alpha @ self.b) * self.b
            M += np.cross(r, f) - inertia * perp_alpha
        f_el, m_el = self.beam.elastic_load(eta_ddot)
        out = np.empty((tip.size, 6))
        out[:, :3] = F + np.outer(f_el, self.d)
        out[:, 3:] = M + np.outer(m_el, self.a) + np.cross(self.c, np.outer(f_el, self.d))
        return out

    # ---- the clock
    def advance(self, seconds: float) -> None:
        """Advance the simulated clock by ``seconds`` (whole 1 ms blocks)."""
        blocks = round(seconds * 1000.0)
        wall0 = time.monotonic()
        t_start = self.time_s
        dt = 1.0 / SENSOR_RATE_HZ
        for _ in range(blocks):
            t0 = self.time_s
            t1 = (self._samples + BLOCK) / SENSOR_RATE_HZ
            ctl = self.controller
            while True:  # controller events inside the block, in time order
                ev = min(self._next_cycle, ctl.next_event())
                if ev > t1 - 1e-12:
                    break
                ctl.tick(ev)
                if ev >= self._next_cycle - 1e-12:
                    self._next_cycle = ev + ctl.cycle_s
            ctl._now = t0 + 0.5 * BLOCK * dt
            self._kinematics(t0 + 0.5 * BLOCK * dt)
            tips, eta_dd = self.beam.step_block(BLOCK, dt, float(self._acc[0]), float(self._acc[1]))
            load = self._load(tips, eta_dd)
            block = self.sensor.process(load)
            ts = np.asarray(t0 + dt * (np.arange(BLOCK) + 1), dtype=float)
            h = self.history
            h.sensor_t.append(ts)
            h.sensor.append(np.asarray(block.values[self.scenario.filter_stage], dtype=float))
            h.raw.append(np.asarray(block.values[0], dtype=float))
            h.saturated.append(block.saturated)
            h.truth_t.append(np.array([t1]))
            h.tip_m.append(tips[-1:])
            q = ctl.trajectory.joints_at(t1)
            h.joints_deg.append(q[None, :])
            u, th = self._clamp_offsets(q)
            h.clamp_u_m.append(np.array([u]))
            h.clamp_theta_rad.append(np.array([th]))
            self._samples += BLOCK
            ctl._now = t1
            if self.realtime:
                ahead = (self.time_s - t_start) / self.realtime - (time.monotonic() - wall0)
                if ahead > 0.002:
                    time.sleep(ahead)

    def _clamp_offsets(self, q_deg: FloatArray) -> tuple[float, float]:
        if self.controller.trajectory.current is None and np.allclose(q_deg, self.scenario.joints_deg):
            return 0.0, 0.0
        pose = self._sensor_pose(q_deg)
        rest = self._rest_pose
        pc = pose[:3, :3] @ self.c + pose[:3, 3]
        pc0 = rest[:3, :3] @ self.c + rest[:3, 3]
        u = float((pc - pc0) @ (rest[:3, :3] @ self.d))
        Rrel = pose[:3, :3] @ rest[:3, :3].T
        axis_w = rest[:3, :3] @ self.a
        vee = np.array([Rrel[2, 1] - Rrel[1, 2], Rrel[0, 2] - Rrel[2, 0], Rrel[1, 0] - Rrel[0, 1]]) / 2.0
        th = math.atan2(float(vee @ axis_w), (np.trace(Rrel) - 1.0) / 2.0)
        return u, th

    def mode_amplitudes_m(self) -> FloatArray:
        """Present tip envelope of each bending mode (m): the ground truth per mode."""
        return self.beam.mode_amplitudes_m()

    # ---- reading
    def _cat(self, items: list[Any]) -> Any:
        if not items:
            return np.zeros(0)
        if len(items) > 1:
            items[:] = [np.concatenate(items)]
        return items[0]

    def wrench(
        self, t0: float, t1: float, rate_hz: float = 1000.0, raw: bool = False
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Sensor samples in [t0, t1] every ``1/rate`` s: (times, wrench in N / N m (n, 6), saturated)."""
        h = self.history
        ts = self._cat(h.sensor_t)
        vals = self._cat(h.raw if raw else h.sensor)
        sat = self._cat(h.saturated)
        if ts.size == 0:
            return np.zeros(0), np.zeros((0, 6)), np.zeros(0, dtype=bool)
        stride = max(1, round(SENSOR_RATE_HZ / rate_hz))
        idx = np.arange(ts.size)
        sel = (ts >= t0 - 1e-9) & (ts <= t1 + 1e-9) & ((idx + 1) % stride == 0)
        return ts[sel], self.sensor.to_physical(vals[sel]), sat[sel]

    def truth(self, t0: float, t1: float) -> dict[str, FloatArray]:
        h = self.history
        ts = self._cat(h.truth_t)
        sel = (ts >= t0 - 1e-9) & (ts <= t1 + 1e-9)
        return {
            "t_s": ts[sel],
            "tip_m": self._cat(h.tip_m)[sel],
            "clamp_u_m": self._cat(h.clamp_u_m)[sel],
            "clamp_theta_rad": self._cat(h.clamp_theta_rad)[sel],
            "joints_deg": self._cat(h.joints_deg).reshape(-1, 6)[sel],
        }
