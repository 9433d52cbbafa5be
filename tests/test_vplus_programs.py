"""The hand-written controller programs load and run in the emulated controller."""

from __future__ import annotations

import numpy as np
import pytest

from emulator.controller.controller import Controller
from vplus_programs import program_text

REST = np.array([0.0, 19.3117, -5.4094, 0.0, 76.0977, 0.0])


def _drive(ctl: Controller, seconds: float) -> None:
    t = ctl.now()
    end = t + seconds
    while t < end:
        t = min(ctl.next_event(), t + ctl.cycle_s, end)
        ctl.tick(t)


def test_programs_load_without_errors() -> None:
    ctl = Controller(REST)
    assert ctl.load(program_text()) == "."
    assert {"dlo.skill", "dlo.restore", "dlo.at.rest"} <= set(ctl.programs)


def test_skill_entry_settles_then_flags() -> None:
    ctl = Controller(REST)
    ctl.load(program_text())
    ctl.load(
        ".PROGRAM user()\n    DURATION 0.3\n    MOVE #PPOINT(2, 19.3117, -5.4094, 0, 76.0977, 0)\n"
        '    CALL dlo.skill(0.5)\n    TYPE "settled at", INT(TIMER(3) * 1000 + 0.5)\n.END\n'
    )
    ctl.globals["dlo.settled"] = 1.0
    ctl.task.timers[3] = 0.0
    assert ctl.execute("user") == "."
    _drive(ctl, 0.5)
    assert ctl.globals["dlo.settled"] == 0.0  # reset as the skill starts
    _drive(ctl, 1.0)
    assert ctl.globals["dlo.settled"] == -1.0  # TRUE
    assert ctl.log[-1] == "settled at 800"  # 0.3 s motion + 0.5 s settle


@pytest.mark.parametrize(("offset", "expected"), [(0.0, -1.0), (0.2, 0.0)])
def test_rest_pose_check(offset: float, expected: float) -> None:
    ctl = Controller(REST + np.array([offset, 0, 0, 0, 0, 0]))
    ctl.load(program_text())
    ctl.load(
        ".PROGRAM chk()\n    AUTO REAL r[6], ok\n"
        + "".join(f"    r[{i + 1}] = {v}\n" for i, v in enumerate(REST))
        + '    CALL dlo.at.rest(r[], 0.05, ok)\n    TYPE "ok", ok\n.END\n'
    )
    assert ctl.execute("chk") == "."
    assert ctl.log[-1] == f"ok {expected:g}"
