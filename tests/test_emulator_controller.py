"""The emulated controller: kinematics, trajectory generator, V+ interpreter, monitor."""

from __future__ import annotations

import numpy as np
import pytest

from emulator.controller import kinematics as kin
from emulator.controller.controller import Controller
from emulator.controller.trajectory import Motion, MotionError, TrajectoryGenerator
from emulator.controller.vplus_parse import VPlusError, parse_programs
from vplus_bridge.robot import rx130

REST = np.array([0.0, 19.3117, -5.4094, 0.0, 76.0977, 0.0])
KIN_TOL = 1e-9


def test_forward_kinematics_agree_with_the_bridge() -> None:
    """Two independent implementations of the same DH table."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = rng.uniform(kin.LIMITS_DEG[:, 0], kin.LIMITS_DEG[:, 1])
        assert kin.forward(np.radians(q)) == pytest.approx(rx130.forward(q), abs=KIN_TOL)


def test_numeric_inverse_meets_the_bridge_closed_form() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(kin.LIMITS_DEG[:, 0] * 0.6, kin.LIMITS_DEG[:, 1] * 0.6)
        T = rx130.forward(q)
        seed = q + rng.normal(0, 3, 6)
        q_num = np.degrees(kin.inverse(T, np.radians(seed)))
        q_closed = rx130.inverse(T, seed)
        assert kin.forward(np.radians(q_num)) == pytest.approx(T, abs=1e-8)
        assert q_num == pytest.approx(q_closed, abs=1e-5)


def _run_to_end(tr: TrajectoryGenerator, t: float = 0.0) -> list:
    segs = []
    while True:
        tr.finish_due(t)
        if tr.start_if_idle(t):
            tr.finalize()
            segs.append(tr.current)
        if tr.current is None:
            return segs
        t = tr.current.t1


def test_trajectory_respects_joint_speeds_and_duration() -> None:
    tr = TrajectoryGenerator(REST)
    target = REST + np.array([60.0, 0, 0, 0, 0, 0])
    tr.submit(Motion(target, speed_pct=50.0))
    (seg,) = _run_to_end(tr)
    t = np.linspace(seg.t0, seg.t1, 2001)
    _, vel, _ = seg.evaluate(t)
    assert np.max(np.abs(vel[:, 0])) <= 0.5 * kin.SPEED_DEG_S[0] * (1 + 1e-9)
    assert tr.position == pytest.approx(target)
    tr.submit(Motion(REST, min_duration_s=3.0))  # DURATION is a minimum time
    (seg,) = _run_to_end(tr, 10.0)
    assert seg.duration == pytest.approx(3.0)
    with pytest.raises(MotionError, match="out of range"):
        tr.submit(Motion(REST + np.array([0, 0, 0, 0, 90.0, 0])))


PROGRAM = """
.PROGRAM main()
    ; comments, labels, AUTO/LOCAL/GLOBAL, arrays, FOR/WHILE/IF/ELSE, CALL, TIMER, TYPE
    AUTO REAL i, arr[5], total
    AUTO LOC #p
    LOCAL count
    GLOBAL shared
    total = 0
    FOR i = 1 TO 5
        arr[i] = i * 2
        total = total + arr[i]
    END
    count = 0
    WHILE count < 3 DO
        count = count + 1
    END
    IF total == 30 AND NOT (count <> 3) THEN
        TYPE "sum", total
    ELSE
        TYPE "wrong"
    END
    CALL double(total, shared)
    TYPE "doubled", shared
    TIMER 1 = 0
    HERE #p
    DECOMPOSE arr[1] = #p
    SET #p = #PPOINT(arr[1] + 2, arr[2], arr[3], arr[4], arr[5], arr[6])
    SPEED 100 ALWAYS
    MOVE #p
    BREAK
    TYPE "timer", INT(TIMER(1) * 100 + 0.5) / 100
    GOTO 10
    TYPE "skipped"
10  TYPE "end", ATAN2(1, 1)
.END
.PROGRAM double(x, y)
    y = x * 2
    RETURN
.END
"""


def _drive(ctl: Controller, seconds: float, t0: float = 0.0) -> float:
    t = t0
    end = t0 + seconds
    while t < end:
        nxt = min(ctl.next_event(), t + ctl.cycle_s, end)
        t = nxt
        ctl.tick(t)
    return t


def test_interpreter_runs_a_real_subset() -> None:
    ctl = Controller(REST)
    assert ctl.load(PROGRAM) == "."
    assert ctl.execute("main") == "."
    _drive(ctl, 2.0)
    assert ctl.status()["task_state"] == "done", ctl.log
    assert ctl.log[0] == "sum 30"
    assert ctl.log[1] == "doubled 60"
    assert ctl.log[2].startswith("timer ") and 0.0 < float(ctl.log[2].split()[1]) < 1.0
    assert ctl.log[3] == "end 45"
    assert "skipped" not in " ".join(ctl.log)
    assert ctl.joints() == pytest.approx(REST + np.array([2.0, 0, 0, 0, 0, 0]))


@pytest.mark.parametrize(
    ("text", "message", "line"),
    [
        (".PROGRAM p()\n    FROB 3\n.END\n", "Unknown instruction FROB", 2),
        (".PROGRAM p()\n    x = (1 + \n.END\n", "Missing value", 2),
        (".PROGRAM p()\n    averyveryverylongname = 1\n.END\n", "Name too long", 2),
        (".PROGRAM p()\n    x = 1\n    AUTO REAL y\n.END\n", "must come before", 3),
        (".PROGRAM p()\n    FOR i = 1 TO 3\n.END\n", "FOR without END", 2),
        (".PROGRAM p()\n    GOTO 77\n.END\n", "Undefined label 77", 2),
        (".PROGRAM p()\n    x = 1\n", "Missing .END", 0),
    ],
)
def test_load_errors_name_the_program_and_line(text: str, message: str, line: int) -> None:
    with pytest.raises(VPlusError) as err:
        parse_programs(text)
    assert message in err.value.message
    assert err.value.program == "p"
    if line:
        assert err.value.line == line
    ctl = Controller(REST)
    reply = ctl.load(text)
    assert reply.startswith("*") and "program p" in reply and "p" not in ctl.programs


def test_runtime_error_stops_everything() -> None:
    text = """.PROGRAM bad()
    AUTO REAL k
    MOVE #PPOINT(10, 19.3117, -5.4094, 0, 76.0977, 0)
    k = undefined.thing + 1
    MOVE #PPOINT(40, 19.3117, -5.4094, 0, 76.0977, 0)
.END
"""
    ctl = Controller(REST)
    assert ctl.load(text) == "."
    reply = ctl.execute("bad")
    assert reply == "*Undefined value undefined.thing* (program bad, line 4)"
    _drive(ctl, 1.0)
    assert ctl.status()["task_state"] == "error"
    # the first motion was queued before the error: it never ran, nothing moves after an error
    assert ctl.joints() == pytest.approx(REST)
    assert not ctl.trajectory.busy


def test_motion_beyond_limits_is_an_error_at_its_line() -> None:
    ctl = Controller(REST)
    ctl.load(".PROGRAM far()\n    MOVE #PPOINT(0, 0, 0, 0, 200, 0)\n.END\n")
    reply = ctl.execute("far")
    assert "out of range" in reply and "(program far, line 2)" in reply
    assert ctl.status()["task_state"] == "error"
    assert ctl.joints() == pytest.approx(REST)


def test_forward_processing_break_and_delay() -> None:
    """MOVE starts a motion and the program goes on; BREAK waits; DELAY holds the arm."""
    text = """.PROGRAM fp()
    TIMER 2 = 0
    DURATION 0.5
    MOVE #PPOINT(5, 19.3117, -5.4094, 0, 76.0977, 0)
    TYPE "after move", INT(TIMER(2) * 1000 + 0.5)
    BREAK
    TYPE "after break", INT(TIMER(2) * 1000 + 0.5)
    DELAY 0.25
    BREAK
    TYPE "after delay", INT(TIMER(2) * 1000 + 0.5)
.END
"""
    ctl = Controller(REST)
    ctl.load(text)
    ctl.execute("fp")
    _drive(ctl, 2.0)
    assert ctl.log == ["after move 0", "after break 500", "after delay 750"]


def test_monitor_commands() -> None:
    ctl = Controller(REST)
    assert ctl.monitor("DO MOVE #PPOINT(1, 19.3117, -5.4094, 0, 76.0977, 0)") == "."
    _drive(ctl, 1.0)
    assert ctl.monitor("WHERE").split()[0] == "1.000"
    assert ctl.monitor("STATUS").startswith("do.cmd done")
    ctl.load(
        ".PROGRAM slow()\n    DURATION 5\n    MOVE #PPOINT(20, 19.3117, -5.4094, 0, 76.0977, 0)\n    BREAK\n.END\n"
    )
    assert ctl.monitor("EXECUTE slow()") == "."
    t = _drive(ctl, 1.0, 1.0)
    assert ctl.monitor("ABORT") == "."
    held = ctl.joints().copy()
    _drive(ctl, 1.0, t)
    assert ctl.joints() == pytest.approx(held)
    assert 1.0 < held[0] < 20.0
    assert ctl.monitor("FROB").startswith("*")
