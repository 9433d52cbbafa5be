"""V+ names: a letter, then letters, digits, '.' or '_'; at most 15 characters; no keyword."""

from __future__ import annotations

import re

from vplus_bridge.core.errors import DampingError

MAX_NAME = 15
NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9._]*$")
#: Keywords and functions a program name must not shadow (V+ rejects reserved words).
RESERVED = frozenset(
    [
        "ABORT",
        "ABS",
        "ACCEL",
        "ALTER",
        "ALTOFF",
        "ALTON",
        "AND",
        "ALWAYS",
        "ANY",
        "APPRO",
        "APPROS",
        "ATAN2",
        "ATTACH",
        "AUTO",
        "BASE",
        "BREAK",
        "BY",
        "CALL",
        "CASE",
        "COARSE",
        "COS",
        "CP",
        "DECOMPOSE",
        "DELAY",
        "DEPART",
        "DEPARTS",
        "DETACH",
        "DISTANCE",
        "DO",
        "DOUBLE",
        "DURATION",
        "ELSE",
        "END",
        "EXECUTE",
        "FALSE",
        "FINE",
        "FOR",
        "FOPEN",
        "GLOBAL",
        "GOTO",
        "HALT",
        "HERE",
        "IF",
        "INT",
        "LOCAL",
        "LOC",
        "MOD",
        "MOVE",
        "MOVES",
        "NONULL",
        "NOT",
        "NULL",
        "OF",
        "OFF",
        "ON",
        "OR",
        "PAUSE",
        "PPOINT",
        "PROGRAM",
        "READ",
        "REAL",
        "RETURN",
        "RX",
        "RY",
        "RZ",
        "SET",
        "SHIFT",
        "SIN",
        "SPEED",
        "SQRT",
        "STOP",
        "TASK",
        "THEN",
        "TIMER",
        "TO",
        "TOOL",
        "TRANS",
        "TRUE",
        "TYPE",
        "UNTIL",
        "VALUE",
        "WAIT",
        "WHERE",
        "WHILE",
        "WRITE",
        "XOR",
    ]
)


def check_name(name: str, field: str = "program_name") -> str:
    """Return ``name`` unchanged if it is a valid V+ program name; refuse it otherwise."""
    if not name or len(name) > MAX_NAME:
        raise DampingError(
            field, f"must be 1 to {MAX_NAME} characters (V+ only keeps the first {MAX_NAME}); got {len(name)}"
        )
    if not NAME_RE.match(name):
        raise DampingError(field, "must start with a letter and contain only letters, digits, '.' and '_'")
    if name.upper() in RESERVED:
        raise DampingError(field, f"{name!r} is a V+ reserved word")
    return name
