"""The emulated V+ controller: programs, one task, the trajectory generator, monitor commands.

``Controller`` is driven by the cell's clock: ``tick(now)`` runs the program and the trajectory
generator at ``now`` (the cell calls it every trajectory cycle and whenever a motion ends).
Monitor replies follow the V+ terminal: ``.`` for done, lines starting with ``*`` for errors.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from emulator.controller import kinematics as kin
from emulator.controller.trajectory import Motion, MotionError, TrajectoryGenerator
from emulator.controller.vplus_parse import Parser, Program, VPlusError, parse_programs, tokenize
from emulator.controller.vplus_runtime import Task, decompose_trans

FloatArray = NDArray[np.float64]


class Controller:
    """Robot 1 on task 0; joint angles in deg (the DH-model convention), locations in mm."""

    def __init__(
        self, joints_deg: FloatArray, cycle_s: float = 0.016, tool_mm: FloatArray | None = None
    ) -> None:
        if not kin.within_limits(joints_deg):
            raise VPlusError("Initial joints outside the joint ranges")
        self.cycle_s = cycle_s
        self.trajectory = TrajectoryGenerator(np.asarray(joints_deg, dtype=float), cycle_s)
        self.programs: dict[str, Program] = {}
        self.globals: dict[str, Any] = {}
        self.log: list[str] = []
        self.tool_mm = np.eye(4) if tool_mm is None else np.asarray(tool_mm, dtype=float)
        self.task = Task(self.programs, self.globals, self, self.log)
        self._now = 0.0

    # ---- the Robot protocol the runtime uses
    def now(self) -> float:
        return self._now

    def joints(self) -> FloatArray:
        return self.trajectory.joints_at(self._now)

    def last_target(self) -> FloatArray:
        return self.trajectory.last_target()

    def can_accept(self) -> bool:
        return self.trajectory.can_accept()

    def submit(self, motion: Motion) -> None:
        self.trajectory.submit(motion)

    def busy(self) -> bool:
        return self.trajectory.busy

    def location(self, joints_deg: FloatArray) -> FloatArray:
        T = kin.forward(np.radians(joints_deg))
        T = T.copy()
        T[:3, 3] *= 1000.0
        return T @ self.tool_mm

    def solve(self, location_mm: FloatArray, seed_deg: FloatArray) -> FloatArray:
        flange = location_mm @ np.linalg.inv(self.tool_mm)
        flange = flange.copy()
        flange[:3, 3] /= 1000.0
        q = np.degrees(kin.inverse(flange, np.radians(seed_deg)))
        # choose the 2 pi equivalent nearest the seed
        q = q + 360.0 * np.round((seed_deg - q) / 360.0)
        return q

    def set_tool(self, tool_mm: FloatArray) -> None:
        self.tool_mm = np.asarray(tool_mm, dtype=float)

    # ---- clock
    def tick(self, now: float) -> None:
        """Bring program and trajectory to ``now``: finish due motions, run, start, run, finalize."""
        self._now = now
        tr = self.trajectory
        tr.finish_due(now)
        self._run_task()
        if tr.start_if_idle(now):
            self._run_task()
        tr.finalize()

    def next_event(self) -> float:
        """When the current motion ends (the cell ticks the controller then as well)."""
        seg = self.trajectory.current
        return seg.t1 if seg is not None else math.inf

    def _run_task(self) -> None:
        try:
            self.task.run()
        except (VPlusError, MotionError) as err:  # pragma: no cover - the task reports its own
            self.log.append(str(err))
        if self.task.state == "error":
            self.trajectory.stop(self._now)

    # ---- monitor commands
    def load(self, text: str) -> str:
        """LOAD: parse every program in the text; all or nothing."""
        try:
            progs = parse_programs(text)
        except VPlusError as err:
            return str(err)
        if self.task.state == "running" and any(p in progs for p in self._running_names()):
            return "*Program in use*"
        self.programs.update(progs)
        return "." if progs else "*No program in the text*"

    def _running_names(self) -> set[str]:
        return {f.program.name for f in self.task.stack}

    def execute(self, name: str, args: list[float] | None = None) -> str:
        if self.task.state == "running":
            return "*Task already running*"
        try:
            self.task.start(name, [float(a) for a in (args or [])])
        except VPlusError as err:
            return str(err)
        self.tick(self._now)
        return str(self.task.error) if self.task.state == "error" else "."

    def abort(self) -> str:
        self.task.abort()
        self.trajectory.stop(self._now)
        return "."

    def do(self, instruction: str) -> str:
        """DO <instruction>: run one instruction as a temporary program."""
        if self.task.state == "running":
            return "*Task already running*"
        text = f".PROGRAM do.cmd()\n{instruction}\n.END\n"
        try:
            progs = parse_programs(text)
        except VPlusError as err:
            return str(err)
        self.programs["do.cmd"] = progs["do.cmd"]
        return self.execute("do.cmd")

    def status(self) -> dict[str, Any]:
        frame = self.task.stack[-1] if self.task.stack else None
        return {
            "task_state": self.task.state,
            "program": frame.program.name if frame else self.task.program_name,
            "line": self.task._line() if frame else None,
            "error": str(self.task.error) if self.task.error else None,
            "moving": self.trajectory.busy,
            "programs": sorted(self.programs),
        }

    def where(self) -> dict[str, Any]:
        q = self.joints()
        loc = self.location(q)
        return {"joints_deg": [float(x) for x in q], "location": decompose_trans(loc)}

    def monitor(self, command: str) -> str:
        """A V+ terminal line: EXECUTE prog(args), ABORT, STATUS, WHERE, DO <instr>."""
        line = command.strip()
        word = line.split(None, 1)[0].upper() if line else ""
        rest = line[len(word) :].strip()
        if word in ("EXECUTE", "EX"):
            try:
                toks = tokenize(rest, "", 0)
                p = Parser(toks, "", 0)
                _kind, name = p.take()
                args = p.args() if p.peek()[1] == "(" else []
                p.done()
                values = [self.task.eval(self._scratch_frame(), a) for a in args]
            except VPlusError as err:
                return str(err)
            return self.execute(name, values)
        if word == "ABORT":
            return self.abort()
        if word == "DO":
            return self.do(rest)
        if word == "STATUS":
            s = self.status()
            return f"{s['program'] or '-'} {s['task_state']}" + (f" {s['error']}" if s["error"] else "")
        if word == "WHERE":
            w = self.where()
            return " ".join(f"{x:.3f}" for x in w["joints_deg"])
        return f"*Unknown command {word}*"

    def _scratch_frame(self) -> Any:
        from emulator.controller.vplus_runtime import Frame

        prog = Program("monitor", [], [], {}, 0)
        return Frame(prog)
