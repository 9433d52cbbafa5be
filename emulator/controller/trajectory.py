"""Trajectory generator: motions queued by the interpreter, executed on the trajectory cycle.

Each motion runs from the previous via point to its target (joint space, deg) in a time ``T``:
the largest of its ``DURATION`` (a minimum time, as in V+) and the time the joint speed
(``SPEED`` % of the joint maxima) and acceleration (``ACCEL`` %) limits allow, and at least one
trajectory cycle (16 ms by default) without a DURATION. Motions follow each other without gaps
in continuous time; ``DELAY`` queues a pause of exactly its length. (Whether a real V+
controller quantises motion starts to its trajectory cycle is unconfirmed; the emulator does
not.) The path of a motion is a cubic Hermite segment whose end
velocities blend into the neighbouring motions (continuous path, Catmull-Rom tangents) when the
next motion is already queued as it starts (V+ forward processing keeps one queued), and a
quintic rest-to-rest profile (zero velocity and acceleration at both ends) otherwise. A motion
to a target outside the joint ranges is refused before it starts. The robot follows the
generator's path exactly (an ideal servo).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from emulator.controller.kinematics import ACCEL_DEG_S2, LIMITS_DEG, SPEED_DEG_S

FloatArray = NDArray[np.float64]


class MotionError(ValueError):
    pass


@dataclass
class Motion:
    target_deg: FloatArray
    min_duration_s: float = 0.0
    speed_pct: float = 100.0
    accel_pct: float = 100.0
    straight: bool = False  # MOVES (joint-interpolated between IK solutions of its end points)
    pause: bool = False  # DELAY: hold the arm for exactly min_duration_s


@dataclass
class Segment:
    t0: float
    duration: float
    p0: FloatArray
    p1: FloatArray
    v0: FloatArray
    v1: FloatArray
    rest_to_rest: bool

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def evaluate(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Positions, velocities, accelerations (deg, deg/s, deg/s^2) at times t, shape (N, 6)."""
        T = self.duration
        s = np.clip((np.asarray(t, dtype=float) - self.t0) / T, 0.0, 1.0)[:, None]
        d = self.p1 - self.p0
        if self.rest_to_rest:
            pos = self.p0 + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
            vel = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / T
            acc = d * (60 * s - 180 * s**2 + 120 * s**3) / T**2
            return pos, vel, acc
        m0, m1 = self.v0 * T, self.v1 * T
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        pos = h00 * self.p0 + h10 * m0 + h01 * self.p1 + h11 * m1
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        vel = (d00 * self.p0 + d10 * m0 + d01 * self.p1 + d11 * m1) / T
        a00, a10, a01, a11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
        acc = (a00 * self.p0 + a10 * m0 + a01 * self.p1 + a11 * m1) / T**2
        return pos, vel, acc


class TrajectoryGenerator:
    """The executing segment and up to ``queue_depth`` queued motions; motions start on cycles.

    Per trajectory cycle the cell calls ``finish_due(now)``, lets the program run,
    ``start_if_idle(now)``, lets the program run again (it may queue the next motion, as forward
    processing allows), then ``finalize()``, which fixes the end velocity of a just-started
    segment from the motion queued behind it.
    """

    def __init__(self, joints_deg: FloatArray, cycle_s: float = 0.016, queue_depth: int = 1) -> None:
        self.cycle_s = cycle_s
        self.queue_depth = queue_depth
        self.position = np.asarray(joints_deg, dtype=float).copy()
        self.queue: deque[Motion] = deque()
        self.current: Segment | None = None
        self._pending_tangent = False
        self._current_motion: Motion | None = None
        self._end_velocity = np.zeros(6)

    @property
    def busy(self) -> bool:
        return self.current is not None or bool(self.queue)

    def last_target(self) -> FloatArray:
        """Joints at the end of everything queued (the seed for the next motion)."""
        if self.queue:
            return self.queue[-1].target_deg.copy() if not self.queue[-1].pause else self._queued_end()
        if self.current is not None:
            return self.current.p1.copy()
        return self.position.copy()

    def _queued_end(self) -> FloatArray:
        for m in reversed(self.queue):
            if not m.pause:
                return m.target_deg.copy()
        return self.current.p1.copy() if self.current is not None else self.position.copy()

    def can_accept(self) -> bool:
        return len(self.queue) < self.queue_depth

    def submit(self, motion: Motion) -> None:
        q = motion.target_deg
        bad = (q < LIMITS_DEG[:, 0] - 1e-9) | (q > LIMITS_DEG[:, 1] + 1e-9)
        if bad.any():
            j = int(np.argmax(bad))
            raise MotionError(f"joint {j + 1} out of range ({q[j]:.3f} deg)")
        self.queue.append(motion)

    def stop(self, now: float) -> None:
        """Hold the arm where it is now (after an error or ABORT): drop every motion."""
        if self.current is not None:
            self.position = self.current.evaluate(np.array([now]))[0][0]
        self.queue.clear()
        self.current = None
        self._end_velocity = np.zeros(6)

    def duration(self, motion: Motion, start: FloatArray, blended: bool) -> float:
        if motion.pause:
            return max(motion.min_duration_s, 1e-9)
        delta = np.abs(motion.target_deg - start)
        vmax = SPEED_DEG_S * max(motion.speed_pct, 1e-6) / 100.0
        amax = ACCEL_DEG_S2 * max(motion.accel_pct, 1e-6) / 100.0
        if blended:  # a via point of a continuous path: the mean velocity is what the limit bounds
            t = max(motion.min_duration_s, float(np.max(delta / vmax)))
        else:  # quintic rest to rest: peak velocity 1.875 d/T, peak acceleration 5.77 d/T^2
            t = max(
                motion.min_duration_s,
                float(np.max(1.875 * delta / vmax)),
                float(np.max(np.sqrt(5.7735 * delta / amax))),
            )
        if motion.min_duration_s <= 0.0:  # no DURATION: at least one trajectory cycle
            t = max(t, self.cycle_s)
        return t

    def finish_due(self, now: float) -> None:
        seg = self.current
        if seg is not None and seg.t1 <= now + 1e-9:
            self.position = seg.p1.copy()
            self._end_velocity = seg.v1.copy()
            self.current = None
        elif seg is None:
            self._end_velocity = np.zeros(6)

    def start_if_idle(self, now: float) -> bool:
        """Start the next queued motion at ``now`` (the end of the previous one, or the present)."""
        if self.current is not None or not self.queue:
            if self.current is None:
                self._end_velocity = np.zeros(6)
            return False
        motion = self.queue.popleft()
        v0 = self._end_velocity
        if motion.pause:
            pos = self.position.copy()
            self.current = Segment(
                now, self.duration(motion, pos, False), pos, pos, np.zeros(6), np.zeros(6), True
            )
            self._current_motion = motion
            self._pending_tangent = False
            return True
        start = self.position.copy()
        T = self.duration(motion, start, bool(np.any(v0)))
        self.current = Segment(now, T, start, motion.target_deg.copy(), v0.copy(), np.zeros(6), False)
        self._current_motion = motion
        self._pending_tangent = True
        return True

    def finalize(self) -> None:
        seg = self.current
        if seg is None or not self._pending_tangent:
            return
        self._pending_tangent = False
        if self.queue and not self.queue[0].pause:
            nxt = self.queue[0]
            T_next = self.duration(nxt, seg.p1, True)
            seg.v1 = (nxt.target_deg - seg.p0) / (seg.duration + T_next)
        seg.rest_to_rest = not np.any(seg.v0) and not np.any(seg.v1)
        if not seg.rest_to_rest:
            assert self._current_motion is not None
            amax = ACCEL_DEG_S2 * max(self._current_motion.accel_pct, 1e-6) / 100.0
            # the velocity change over the segment must respect the acceleration limit
            seg.duration = max(seg.duration, float(np.max(np.abs(seg.v1 - seg.v0) / amax)))

    def joints_at(self, t: float) -> FloatArray:
        if self.current is None:
            return self.position.copy()
        return self.current.evaluate(np.array([t]))[0][0]
