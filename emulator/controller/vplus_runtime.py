"""Executes parsed V+ programs: one task, values, motions through the controller's robot.

Values: reals (floats; TRUE is -1, FALSE 0), strings, transformations (4x4, mm) and precision
points (six joint angles, deg). Trigonometric functions work in degrees, as in V+. A variable
read before it is assigned is ``*Undefined value*``. Any error stops the task and every motion
(the arm holds where it is): nothing moves after an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from emulator.controller.trajectory import Motion, MotionError
from emulator.controller.vplus_parse import Instr, Program, VPlusError

FloatArray = NDArray[np.float64]
TRUE, FALSE = -1.0, 0.0
INSTRUCTION_BUDGET = 200_000  # per run() call; a busy loop then yields to the next cycle


@dataclass
class PPoint:
    joints: FloatArray


@dataclass
class Trans:
    matrix: FloatArray  # 4x4, mm


class Robot(Protocol):
    def now(self) -> float: ...
    def joints(self) -> FloatArray: ...
    def last_target(self) -> FloatArray: ...
    def can_accept(self) -> bool: ...
    def submit(self, motion: Motion) -> None: ...
    def busy(self) -> bool: ...
    def location(self, joints_deg: FloatArray) -> FloatArray: ...
    def solve(self, location_mm: FloatArray, seed_deg: FloatArray) -> FloatArray: ...
    def set_tool(self, tool_mm: FloatArray) -> None: ...


def rot(axis: int, deg: float) -> FloatArray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    R = np.eye(4)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def trans(
    x: float, y: float, z: float, yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0
) -> FloatArray:
    """V+ TRANS: X, Y, Z in mm and Euler Z-Y-Z' angles in deg."""
    T = rot(2, yaw) @ rot(1, pitch) @ rot(2, roll)
    T[:3, 3] = (x, y, z)
    return T


def decompose_trans(T: FloatArray) -> list[float]:
    R = T[:3, :3]
    pitch = math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])
    if abs(math.sin(pitch)) < 1e-12:
        yaw, roll = 0.0, math.atan2(R[1, 0], R[0, 0])
    else:
        yaw, roll = math.atan2(R[1, 2], R[0, 2]), math.atan2(R[2, 1], -R[2, 0])
    return [float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), *(math.degrees(a) for a in (yaw, pitch, roll))]


@dataclass
class Frame:
    program: Program
    pc: int = 0
    autos: dict[str, Any] = field(default_factory=dict)
    refs: dict[str, tuple[dict[str, Any], str]] = field(default_factory=dict)  # by reference: (store, name)


@dataclass
class MotionState:
    speed: float = 100.0
    speed_next: float | None = None
    duration: float = 0.0
    duration_next: float | None = None
    accel: float = 100.0


class Task:
    """One V+ task: a call stack, motion settings and a blocked-on condition."""

    def __init__(
        self, programs: dict[str, Program], globals_: dict[str, Any], robot: Robot, log: list[str]
    ) -> None:
        self.programs, self.globals, self.robot, self.log = programs, globals_, robot, log
        self.locals: dict[str, dict[str, Any]] = {}
        self.stack: list[Frame] = []
        self.state = "idle"  # idle | running | error | done | aborted
        self.block: tuple[Any, ...] | None = None
        self.error: VPlusError | None = None
        self.motion = MotionState()
        self.timers: dict[int, float] = {}
        self.program_name: str | None = None

    # ---- lifecycle
    def start(self, name: str, args: list[Any]) -> None:
        prog = self.programs.get(name.lower())
        if prog is None:
            raise VPlusError(f"Undefined program {name}")
        self.stack = [self._frame(prog, args, [])]
        self.program_name = prog.name
        self.state, self.block, self.error = "running", None, None
        self.motion = MotionState()

    def _frame(self, prog: Program, args: list[Any], refs: list[tuple[dict[str, Any], str] | None]) -> Frame:
        if len(args) > len(prog.params):
            raise VPlusError("Too many arguments", prog.name, prog.first_line)
        f = Frame(prog)
        for i, p in enumerate(prog.params):
            ref = refs[i] if i < len(refs) else None
            if ref is not None:
                f.refs[p] = ref
            elif i < len(args):
                f.autos[p] = args[i]
        store_local = self.locals.setdefault(prog.name, {})
        for scope, _typ, var, dims in prog.decls:
            target = f.autos if scope == "AUTO" else store_local if scope == "LOCAL" else self.globals
            target.setdefault(var, {} if dims else None)  # None: declared, not yet defined
        return f

    def abort(self) -> None:
        if self.state == "running":
            self.state = "aborted"
        self.block = None

    # ---- running
    def run(self) -> None:
        if self.state != "running":
            return
        try:
            if self.block is not None and not self._unblocked():
                return
            self.block = None
            for _ in range(INSTRUCTION_BUDGET):
                if not self.stack:
                    self.state = "done"
                    return
                frame = self.stack[-1]
                if frame.pc >= len(frame.program.code):
                    self.stack.pop()
                    continue
                ins = frame.program.code[frame.pc]
                frame.pc += 1
                self._exec(frame, ins)
                if self.block is not None or self.state != "running":
                    return
        except VPlusError as err:
            self._fail(err)
        except MotionError as err:
            name = self.stack[-1].program.name if self.stack else ""
            self._fail(VPlusError(str(err), name, self._line()))

    def _line(self) -> int:
        if not self.stack:
            return 0
        f = self.stack[-1]
        ins = f.program.code[max(f.pc - 1, 0)] if f.program.code else None
        return ins.line if ins else 0

    def _fail(self, err: VPlusError) -> None:
        self.state, self.error, self.block = "error", err, None
        self.log.append(str(err))

    def _unblocked(self) -> bool:
        assert self.block is not None
        kind = self.block[0]
        if kind == "break":
            return not self.robot.busy()
        if kind == "motion":
            if not self.robot.can_accept():
                return False
            self.robot.submit(self.block[1])
            return True
        if kind == "wait":
            return self._truth(self.block[1], self.block[2])
        return True

    # ---- helpers
    def err(self, frame: Frame, msg: str) -> VPlusError:
        ins = frame.program.code[frame.pc - 1]
        return VPlusError(msg, frame.program.name, ins.line)

    def _truth(self, frame: Frame, e: Any) -> bool:
        v = self.eval(frame, e)
        if not isinstance(v, float):
            raise self.err(frame, "Real value expected")
        return v != 0.0

    def _lookup_store(self, frame: Frame, name: str) -> dict[str, Any]:
        if name in frame.autos:
            return frame.autos
        loc = self.locals.get(frame.program.name, {})
        if name in loc:
            return loc
        return self.globals

    def _where(self, frame: Frame, name: str) -> tuple[dict[str, Any], str]:
        """The store and key holding a name (parameters passed by reference resolve to the caller's)."""
        if name in frame.refs:
            return frame.refs[name]
        return self._lookup_store(frame, name), name

    def _get(self, frame: Frame, name: str, idx: list[Any]) -> Any:
        store, key_name = self._where(frame, name)
        if key_name not in store or store[key_name] is None:
            raise self.err(frame, f"Undefined value {name}")
        val = store[key_name]
        if idx:
            if not isinstance(val, dict):
                raise self.err(frame, f"{name} is not an array")
            key = tuple(int(self._num(frame, i)) for i in idx)
            if key not in val:
                raise self.err(frame, f"Undefined value {name}[{', '.join(map(str, key))}]")
            return val[key]
        if isinstance(val, dict):
            raise self.err(frame, f"{name} is an array: give an index")
        return val

    def _set(self, frame: Frame, target: Any, value: Any) -> None:
        _, name, idx = target
        if name.startswith("#") and not isinstance(value, PPoint):
            raise self.err(frame, f"{name} is a precision point: assign a precision point")
        if not name.startswith("#") and isinstance(value, PPoint):
            raise self.err(frame, "A precision point needs a name starting with #")
        store, key_name = self._where(frame, name)
        if idx:
            arr = store.get(key_name)
            if not isinstance(arr, dict):
                arr = {}
                store[key_name] = arr
            key = tuple(int(self._num(frame, i)) for i in idx)
            if any(k < 0 for k in key):
                raise self.err(frame, "Negative array index")
            arr[key] = value
        else:
            if isinstance(store.get(key_name), dict):
                raise self.err(frame, f"{name} is an array: give an index")
            store[key_name] = value

    def _num(self, frame: Frame, e: Any) -> float:
        v = self.eval(frame, e)
        if not isinstance(v, float):
            raise self.err(frame, "Real value expected")
        return v

    def _loc(self, frame: Frame, e: Any) -> FloatArray:
        """A location as a transformation (mm); precision points through forward kinematics."""
        v = self.eval(frame, e)
        if isinstance(v, Trans):
            return v.matrix
        if isinstance(v, PPoint):
            return self.robot.location(v.joints)
        raise self.err(frame, "Location expected")

    def eval(self, frame: Frame, e: Any) -> Any:
        kind = e[0]
        if kind == "num":
            return float(e[1])
        if kind == "str":
            return e[1]
        if kind == "var":
            name, idx = e[1], e[2]
            up = name.upper()
            if not idx and up in ("TRUE", "ON"):
                return TRUE
            if not idx and up in ("FALSE", "OFF"):
                return FALSE
            if not idx and up == "PI":
                return math.pi
            if not idx and up == "HERE":
                return Trans(self.robot.location(self.robot.joints()))
            return self._get(frame, name, idx)
        if kind == "un":
            v = self._num(frame, e[2])
            return -v if e[1] == "-" else (TRUE if v == 0.0 else FALSE)
        if kind == "bin":
            return self._binary(frame, e[1], e[2], e[3])
        if kind == "shift":
            T = self._loc(frame, e[1]).copy()
            comps = [self._num(frame, c) for c in e[2]]
            for i, c in enumerate(comps[:3]):
                T[i, 3] += c
            return Trans(T)
        if kind == "call":
            return self._call(frame, e[1], e[2])
        raise self.err(frame, "Invalid expression")

    def _binary(self, frame: Frame, op: str, a: Any, b: Any) -> Any:
        if op == ":":
            return Trans(self._loc(frame, a) @ self._loc(frame, b))
        if op in ("AND", "OR", "XOR"):
            x, y = self._num(frame, a) != 0, self._num(frame, b) != 0
            r = (x and y) if op == "AND" else (x or y) if op == "OR" else (x != y)
            return TRUE if r else FALSE
        x, y = self.eval(frame, a), self.eval(frame, b)
        if op in ("==", "<>") and isinstance(x, str) and isinstance(y, str):
            return TRUE if (x == y) == (op == "==") else FALSE
        if not isinstance(x, float) or not isinstance(y, float):
            raise self.err(frame, "Real value expected")
        if op == "+":
            return x + y
        if op == "-":
            return x - y
        if op == "*":
            return x * y
        if op == "/":
            if y == 0.0:
                raise self.err(frame, "Division by zero")
            return x / y
        if op == "MOD":
            if y == 0.0:
                raise self.err(frame, "Division by zero")
            return math.fmod(x, y)
        if op == "^":
            try:
                return float(x**y)
            except (OverflowError, ZeroDivisionError, TypeError) as err:
                raise self.err(frame, "Arithmetic overflow") from err
        cmp = {"==": x == y, "<>": x != y, "<": x < y, ">": x > y, "<=": x <= y, ">=": x >= y}[op]
        return TRUE if cmp else FALSE

    def _call(self, frame: Frame, fn: str, args: list[Any]) -> Any:
        def nums(n: int) -> list[float]:
            if len(args) != n:
                raise self.err(frame, f"{fn} takes {n} argument{'s' if n != 1 else ''}")
            return [self._num(frame, a) for a in args]

        if fn == "#PPOINT":
            vals = [self._num(frame, a) for a in args]
            if not 1 <= len(vals) <= 6:
                raise self.err(frame, "#PPOINT takes 1 to 6 joint values")
            return PPoint(np.array(vals + [0.0] * (6 - len(vals))))
        if fn == "TRANS":
            vals = [self._num(frame, a) for a in args]
            if len(vals) > 6:
                raise self.err(frame, "TRANS takes at most 6 values")
            return Trans(trans(*(vals + [0.0] * (6 - len(vals)))))
        if fn in ("RX", "RY", "RZ"):
            (a,) = nums(1)
            return Trans(rot("XYZ".index(fn[1]), a))
        if fn == "INVERSE":
            T = self._loc(frame, args[0])
            return Trans(np.asarray(np.linalg.inv(T), dtype=float))
        if fn in ("DX", "DY", "DZ"):
            T = self._loc(frame, args[0])
            return float(T["XYZ".index(fn[1]), 3])
        if fn == "ABS":
            return abs(nums(1)[0])
        if fn == "SQRT":
            (x,) = nums(1)
            if x < 0:
                raise self.err(frame, "Negative square root")
            return math.sqrt(x)
        if fn in ("SIN", "COS", "TAN"):
            (x,) = nums(1)
            return float(getattr(math, fn.lower())(math.radians(x)))
        if fn == "ATAN2":
            y, x = nums(2)
            return math.degrees(math.atan2(y, x))
        if fn == "INT":
            return float(math.trunc(nums(1)[0]))
        if fn == "SIGN":
            (x,) = nums(1)
            return float((x > 0) - (x < 0))
        if fn in ("MAX", "MIN"):
            vals = [self._num(frame, a) for a in args]
            if not vals:
                raise self.err(frame, f"{fn} needs arguments")
            return max(vals) if fn == "MAX" else min(vals)
        if fn == "TIMER":
            (n,) = nums(1)
            start = self.timers.get(int(n), 0.0)
            return self.robot.now() - start
        raise self.err(frame, f"Unknown function {fn}")

    def _target_joints(self, frame: Frame, value: Any) -> FloatArray:
        if isinstance(value, PPoint):
            return value.joints.copy()
        if isinstance(value, Trans):
            try:
                return self.robot.solve(value.matrix, self.robot.last_target())
            except ValueError as err:
                raise self.err(frame, f"Location out of range: {err}") from err
        raise self.err(frame, "Location expected")

    def _motion(self, target: FloatArray, straight: bool = False, pause_s: float | None = None) -> Motion:
        st = self.motion
        speed = st.speed_next if st.speed_next is not None else st.speed
        duration = st.duration_next if st.duration_next is not None else st.duration
        st.speed_next = st.duration_next = None
        if pause_s is not None:
            return Motion(self.robot.last_target(), pause_s, pause=True)
        return Motion(target, duration, speed, st.accel, straight)

    def _queue(self, motion: Motion) -> None:
        if self.robot.can_accept():
            self.robot.submit(motion)
        else:
            # submit() checks the limits now, so an out-of-range target fails at its line
            from emulator.controller.kinematics import within_limits

            if not motion.pause and not within_limits(motion.target_deg):
                raise MotionError(f"joint out of range in {np.round(motion.target_deg, 3).tolist()}")
            self.block = ("motion", motion)

    def _exec(self, frame: Frame, ins: Instr) -> None:
        op, a = ins.op, ins.args
        if op == "assign":
            self._set(frame, a[0], self.eval(frame, a[1]))
        elif op == "jump_if_not":
            if not self._truth(frame, a[0]):
                frame.pc = a[1]
        elif op == "jump":
            frame.pc = a[0]
        elif op == "for_check":
            var, stop, step, end = a
            v = self._get(frame, var, [])
            s = self._num(frame, step)
            if (s >= 0 and v > self._num(frame, stop)) or (s < 0 and v < self._num(frame, stop)):
                frame.pc = end
        elif op == "for_next":
            var, step, check = a
            self._set(frame, ("var", var, []), self._get(frame, var, []) + self._num(frame, step))
            frame.pc = check
        elif op == "goto":
            frame.pc = frame.program.labels[a[0]]
        elif op == "noop":
            pass
        elif op == "type":
            parts = []
            for item in a:
                v = self.eval(frame, item)
                parts.append(v if isinstance(v, str) else f"{v:g}" if isinstance(v, float) else str(v))
            self.log.append(" ".join(parts))
        elif op == "here":
            q = self.robot.joints()
            name = a[0][1]
            self._set(frame, a[0], PPoint(q) if name.startswith("#") else Trans(self.robot.location(q)))
        elif op == "decompose":
            _, name, idx = a[0]
            v = self.eval(frame, a[1])
            comps = (
                list(v.joints)
                if isinstance(v, PPoint)
                else decompose_trans(v.matrix)
                if isinstance(v, Trans)
                else None
            )
            if comps is None:
                raise self.err(frame, "Location expected")
            base = [int(self._num(frame, i)) for i in idx] or [0]
            for k, c in enumerate(comps):
                key = [*base[:-1], base[-1] + k]
                self._set(frame, ("var", name, [("num", float(x)) for x in key]), float(c))
        elif op == "motion":
            word, first, second = a
            if word in ("DEPART", "DEPARTS"):
                d = self._num(frame, first)
                here = self.robot.location(self.robot.last_target())
                target = self._target_joints(frame, Trans(here @ trans(0, 0, -d)))
            else:
                value = self.eval(frame, first)
                if word in ("APPRO", "APPROS"):
                    d = self._num(frame, second) if second is not None else 0.0
                    loc = value.matrix if isinstance(value, Trans) else self.robot.location(value.joints)
                    value = Trans(loc @ trans(0, 0, -d))
                target = self._target_joints(frame, value)
            self._queue(self._motion(target, straight=word in ("MOVES", "APPROS", "DEPARTS")))
        elif op == "delay":
            t = self._num(frame, a[0])
            if t < 0:
                raise self.err(frame, "Negative delay")
            if t > 0:
                self._queue(self._motion(np.zeros(6), pause_s=t))
        elif op == "break":
            self.block = ("break",)
        elif op == "wait":
            if not self._truth(frame, a[0]):
                self.block = ("wait", frame, a[0])
        elif op == "speed":
            v = self._num(frame, a[0])
            if not 0 < v <= 100:
                raise self.err(frame, "SPEED must be in (0, 100]")
            if a[1]:
                self.motion.speed = v
            else:
                self.motion.speed_next = v
        elif op == "duration":
            v = self._num(frame, a[0])
            if v < 0:
                raise self.err(frame, "Negative DURATION")
            if a[1]:
                self.motion.duration = v
            else:
                self.motion.duration_next = v
        elif op == "accel":
            acc = self._num(frame, a[1])
            if not 0 < acc <= 100:
                raise self.err(frame, "ACCEL must be in (0, 100]")
            self.motion.accel = acc
        elif op == "timer":
            n = int(self._num(frame, a[0]))
            if not 1 <= n <= 15:
                raise self.err(frame, "TIMER number must be 1 to 15")
            self.timers[n] = self.robot.now() - self._num(frame, a[1])
        elif op == "tool":
            self.robot.set_tool(self._loc(frame, a[0]))
        elif op == "call":
            name, args = a
            prog = self.programs.get(name)
            if prog is None:
                raise self.err(frame, f"Undefined program {name}")
            if len(self.stack) > 64:
                raise self.err(frame, "Too many nested CALLs")
            # V+ passes variables (and whole arrays, "a[]") by reference, expressions by value.
            values: list[Any] = []
            refs: list[tuple[dict[str, Any], str] | None] = []
            for arg in args:
                by_ref = arg[0] == "arrayref" or (
                    arg[0] == "var" and not arg[2] and arg[1].upper() not in ("TRUE", "FALSE", "PI", "HERE")
                )
                if by_ref:
                    store, ref_key = self._where(frame, arg[1])
                    if arg[0] == "arrayref":
                        store.setdefault(ref_key, {})
                    values.append(None)
                    refs.append((store, ref_key))
                else:
                    values.append(self.eval(frame, arg))
                    refs.append(None)
            self.stack.append(self._frame(prog, values, refs))
        elif op == "return":
            self.stack.pop()
        elif op == "halt":
            self.stack.clear()
        else:
            raise self.err(frame, f"Unknown instruction {op}")
