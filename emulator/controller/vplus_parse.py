"""V+ program text -> programs of flat instructions (a subset of V+; see docs/emulator.md).

Lines are ``[label] instruction [;comment]``. Block statements (FOR/WHILE/IF) compile to
jumps, so GOTO and labels work anywhere in a program. Every error names the program and the
line: ``VPlusError("*Unknown instruction*", program, line)``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

MAX_NAME = 15


class VPlusError(Exception):
    """A V+-style error: ``*Message*`` with the program and the line (1 = the .PROGRAM line)."""

    def __init__(self, message: str, program: str = "", line: int = 0) -> None:
        self.message, self.program, self.line = message, program, line
        where = f" (program {program}, line {line})" if program else ""
        super().__init__(f"*{message}*{where}")


TOKEN_RE = re.compile(
    r"""\s*(?:
    (?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<str>"[^"]*")
  | (?P<name>[#$]?[A-Za-z][A-Za-z0-9._]*)
  | (?P<op>==|<>|<=|>=|[-+*/^()\[\],:=<>])
    )""",
    re.VERBOSE,
)

MOTION_WORDS = {"MOVE", "MOVES", "APPRO", "APPROS", "DEPART", "DEPARTS"}
NOOP_WORDS = {"CP", "COARSE", "FINE", "NONULL", "NULL", "MULTIPLE", "SINGLE"}
KNOWN = (
    {
        "AUTO",
        "LOCAL",
        "GLOBAL",
        "FOR",
        "END",
        "WHILE",
        "IF",
        "ELSE",
        "CALL",
        "RETURN",
        "WAIT",
        "TIMER",
        "TYPE",
    }
    | {
        "SET",
        "HERE",
        "DECOMPOSE",
        "SPEED",
        "ACCEL",
        "DURATION",
        "DELAY",
        "BREAK",
        "GOTO",
        "TOOL",
        "HALT",
        "STOP",
    }
    | MOTION_WORDS
    | NOOP_WORDS
)


def strip_comment(line: str) -> str:
    """The line without its ``;`` comment (a ``;`` inside a string is kept)."""
    quoted = False
    for i, ch in enumerate(line):
        if ch == '"':
            quoted = not quoted
        elif ch == ";" and not quoted:
            return line[:i]
    return line


def tokenize(text: str, program: str, line: int) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = TOKEN_RE.match(text, pos)
        if not m or m.end() == pos:
            raise VPlusError(f"Invalid character {text[pos:].strip()[:1]!r}", program, line)
        kind = m.lastgroup or ""
        val = m.group(kind)
        if kind == "name":
            bare = val.lstrip("#$")
            if len(bare) > MAX_NAME:
                raise VPlusError(f"Name too long: {val} (more than {MAX_NAME} characters)", program, line)
        out.append((kind, val))
        pos = m.end()
        while pos < len(text) and text[pos].isspace():
            pos += 1
    return out


# ---- expressions: tuples ("num", v) ("str", s) ("var", name, [idx...]) ("call", NAME, [args])
#      ("un", op, e) ("bin", op, a, b) ("shift", loc, [x, y, z])


class Parser:
    def __init__(self, tokens: list[tuple[str, str]], program: str, line: int) -> None:
        self.t, self.i, self.program, self.line = tokens, 0, program, line

    def err(self, msg: str) -> VPlusError:
        return VPlusError(msg, self.program, self.line)

    def peek(self, k: int = 0) -> tuple[str, str]:
        j = self.i + k
        return self.t[j] if j < len(self.t) else ("eof", "")

    def word(self, k: int = 0) -> str:
        kind, val = self.peek(k)
        return val.upper() if kind == "name" else ""

    def take(self, val: str | None = None) -> tuple[str, str]:
        tok = self.peek()
        if tok[0] == "eof":
            raise self.err("Unexpected end of instruction")
        if val is not None and (tok[1].upper() if tok[0] == "name" else tok[1]) != val:
            raise self.err(f"Expected {val!r}, found {tok[1]!r}")
        self.i += 1
        return tok

    def accept(self, val: str) -> bool:
        tok = self.peek()
        if (tok[1].upper() if tok[0] == "name" else tok[1]) == val and tok[0] != "eof":
            self.i += 1
            return True
        return False

    def done(self) -> None:
        if self.peek()[0] != "eof":
            raise self.err(f"Unexpected {self.peek()[1]!r}")

    def expr(self) -> Any:
        return self._or()

    def _or(self) -> Any:
        a = self._and()
        while self.word() in ("OR", "XOR"):
            op = self.take()[1].upper()
            a = ("bin", op, a, self._and())
        return a

    def _and(self) -> Any:
        a = self._not()
        while self.word() == "AND":
            self.take()
            a = ("bin", "AND", a, self._not())
        return a

    def _not(self) -> Any:
        if self.word() == "NOT":
            self.take()
            return ("un", "NOT", self._not())
        return self._cmp()

    def _cmp(self) -> Any:
        a = self._add()
        while self.peek()[1] in ("==", "<>", "<", ">", "<=", ">="):
            op = self.take()[1]
            a = ("bin", op, a, self._add())
        return a

    def _add(self) -> Any:
        a = self._mul()
        while self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            a = ("bin", op, a, self._mul())
        return a

    def _mul(self) -> Any:
        a = self._unary()
        while self.peek()[1] in ("*", "/") or self.word() == "MOD":
            op = self.take()[1].upper()
            a = ("bin", op, a, self._unary())
        return a

    def _unary(self) -> Any:
        if self.peek()[1] == "-":
            self.take()
            return ("un", "-", self._unary())
        if self.peek()[1] == "+":
            self.take()
            return self._unary()
        return self._pow()

    def _pow(self) -> Any:
        a = self._compose()
        if self.peek()[1] == "^":
            self.take()
            return ("bin", "^", a, self._unary())
        return a

    def _compose(self) -> Any:
        a = self._primary()
        while self.peek()[1] == ":":
            self.take()
            a = ("bin", ":", a, self._primary())
        return a

    def args(self) -> list[Any]:
        self.take("(")
        out: list[Any] = []
        if self.peek()[1] != ")":
            out.append(self.expr())
            while self.accept(","):
                out.append(self.expr())
        self.take(")")
        return out

    def _primary(self) -> Any:
        kind, val = self.peek()
        if kind == "num":
            self.take()
            return ("num", float(val))
        if kind == "str":
            self.take()
            return ("str", val[1:-1])
        if val == "(":
            self.take()
            e = self.expr()
            self.take(")")
            return e
        if kind == "name":
            self.take()
            up = val.upper()
            if up == "SHIFT":
                self.take("(")
                loc = self.expr()
                self.take("BY")
                comps = [self.expr()]
                while self.accept(","):
                    comps.append(self.expr())
                self.take(")")
                return ("shift", loc, comps)
            if self.peek()[1] == "(":
                return ("call", up, self.args())
            idx: list[Any] = []
            if self.peek()[1] == "[":
                self.take()
                if self.peek()[1] != "]":
                    idx.append(self.expr())
                    while self.accept(","):
                        idx.append(self.expr())
                self.take("]")
            return ("var", val.lower(), idx)
        raise self.err(f"Unexpected {val!r}" if val else "Missing value")


@dataclass
class Instr:
    op: str
    line: int
    args: tuple[Any, ...] = ()


@dataclass
class Program:
    name: str
    params: list[str]
    code: list[Instr]
    labels: dict[int, int]
    first_line: int
    decls: list[tuple[str, str, str, list[Any]]] = field(default_factory=list)  # (scope, type, name, dims)


def parse_programs(text: str) -> dict[str, Program]:
    """Parse a .V2 file's text (several programs allowed); raises VPlusError."""
    lines = text.replace("\r\n", "\n").replace("\r", "\n").replace("\x1a", "").split("\n")
    programs: dict[str, Program] = {}
    i = 0
    while i < len(lines):
        raw = strip_comment(lines[i]).strip()
        if not raw:
            i += 1
            continue
        if not raw.upper().startswith(".PROGRAM"):
            raise VPlusError(f"Instruction outside a .PROGRAM at line {i + 1}")
        header = raw[len(".PROGRAM") :].strip()
        m = re.match(r"^([A-Za-z][A-Za-z0-9._]*)\s*(?:\((.*)\))?\s*$", header)
        if not m:
            raise VPlusError("Invalid program name", header[:16], 1)
        name = m.group(1).lower()
        if len(name) > MAX_NAME:
            raise VPlusError(f"Name too long: {name}", name[:MAX_NAME], 1)
        params = [
            p.strip().lower().removesuffix("[]").strip() for p in (m.group(2) or "").split(",") if p.strip()
        ]
        body: list[tuple[int, str]] = []
        j = i + 1
        while j < len(lines) and not lines[j].strip().upper().startswith(".END"):
            body.append((j - i + 1, lines[j]))
            j += 1
        if j >= len(lines):
            raise VPlusError("Missing .END", name, j - i)
        if name in programs:
            raise VPlusError("Program already defined", name, 1)
        programs[name] = _compile(name, params, body, i + 1)
        i = j + 1
    return programs


def _compile(name: str, params: list[str], body: list[tuple[int, str]], first_line: int) -> Program:
    code: list[Instr] = []
    labels: dict[int, int] = {}
    stack: list[tuple[str, int, list[int]]] = []  # (kind, line, [patch indices / loop start])
    decls: list[tuple[str, str, str, list[Any]]] = []
    executable_seen = False
    for line_no, raw in body:
        text = strip_comment(raw).strip()
        if not text:
            continue
        toks = tokenize(text, name, line_no)
        if toks and toks[0][0] == "num" and "." not in toks[0][1]:
            labels[int(toks[0][1])] = len(code)
            toks = toks[1:]
            if not toks:
                continue
        p = Parser(toks, name, line_no)
        w = p.word()
        if w in ("AUTO", "LOCAL", "GLOBAL"):
            if executable_seen:
                raise VPlusError(f"{w} must come before the first executable instruction", name, line_no)
            p.take()
            typ = "REAL"
            if p.word() in ("REAL", "DOUBLE", "LOC", "STRING"):
                typ = p.take()[1].upper()
            while True:
                kind, var = p.take()
                if kind != "name":
                    raise VPlusError("Variable name expected", name, line_no)
                dims: list[Any] = []
                if p.accept("["):
                    dims.append(p.expr())
                    while p.accept(","):
                        dims.append(p.expr())
                    p.take("]")
                decls.append((w, typ, var.lower(), dims))
                if not p.accept(","):
                    break
            p.done()
            continue
        executable_seen = True
        if w == "FOR":
            p.take()
            _, var = p.take()
            p.take("=")
            start = p.expr()
            p.take("TO")
            stop = p.expr()
            step = p.expr() if p.accept("STEP") else ("num", 1.0)
            p.done()
            code.append(Instr("assign", line_no, (("var", var.lower(), []), start)))
            check = len(code)
            code.append(Instr("for_check", line_no, (var.lower(), stop, step, None)))
            stack.append(("FOR", line_no, [check]))
            continue
        if w == "WHILE":
            p.take()
            cond = p.expr()
            p.take("DO")
            p.done()
            check = len(code)
            code.append(Instr("jump_if_not", line_no, (cond, None)))
            stack.append(("WHILE", line_no, [check]))
            continue
        if w == "IF":
            p.take()
            cond = p.expr()
            p.take("THEN")
            p.done()
            code.append(Instr("jump_if_not", line_no, (cond, None)))
            stack.append(("IF", line_no, [len(code) - 1]))
            continue
        if w == "ELSE":
            p.take()
            p.done()
            if not stack or stack[-1][0] != "IF":
                raise VPlusError("ELSE without IF", name, line_no)
            kind, l0, patches = stack.pop()
            code.append(Instr("jump", line_no, (None,)))
            _patch(code, patches[0], len(code))
            stack.append(("ELSE", l0, [len(code) - 1]))
            continue
        if w == "END":
            p.take()
            p.done()
            if not stack:
                raise VPlusError("END without FOR, WHILE or IF", name, line_no)
            kind, l0, patches = stack.pop()
            if kind == "FOR":
                check = patches[0]
                var, stop, step, _ = code[check].args
                code.append(Instr("for_next", line_no, (var, step, check)))
                code[check].args = (var, stop, step, len(code))
            elif kind == "WHILE":
                code.append(Instr("jump", line_no, (patches[0],)))
                _patch(code, patches[0], len(code))
            else:
                _patch(code, patches[0], len(code))
            continue
        code.append(_simple(p, w, name, line_no))
    if stack:
        kind, l0, _ = stack[-1]
        raise VPlusError(f"{kind} without END", name, l0)
    for ins in code:
        if ins.op == "goto" and ins.args[0] not in labels:
            raise VPlusError(f"Undefined label {ins.args[0]}", name, ins.line)
    return Program(name, params, code, labels, first_line, decls)


def _patch(code: list[Instr], index: int, target: int) -> None:
    ins = code[index]
    ins.args = (*ins.args[:-1], target)


def _simple(p: Parser, w: str, name: str, line: int) -> Instr:
    """One non-block instruction."""
    if w == "":
        tok = p.peek()
        raise VPlusError(f"Unknown instruction {tok[1]!r}", name, line)
    if w not in KNOWN:
        # an assignment "x = expr" or "a[i] = expr"
        if p.peek(1)[1] in ("=", "["):
            target = p._primary()
            if target[0] != "var":
                raise VPlusError("Invalid assignment", name, line)
            p.take("=")
            value = p.expr()
            p.done()
            return Instr("assign", line, (target, value))
        raise VPlusError(f"Unknown instruction {p.peek()[1].upper()}", name, line)
    p.take()
    if w in NOOP_WORDS:
        while p.peek()[0] != "eof":
            p.take()
        return Instr("noop", line)
    if w == "SET":
        target = p._primary()
        p.take("=")
        value = p.expr()
        p.done()
        return Instr("assign", line, (target, value))
    if w == "HERE":
        target = p._primary()
        p.done()
        return Instr("here", line, (target,))
    if w == "DECOMPOSE":
        target = p._primary()
        p.take("=")
        value = p.expr()
        p.done()
        return Instr("decompose", line, (target, value))
    if w in MOTION_WORDS:
        first = p.expr()
        second = p.expr() if p.accept(",") else None
        p.done()
        return Instr("motion", line, (w, first, second))
    if w == "SPEED":
        values = [p.expr()]
        while p.accept(","):
            values.append(p.expr())
        always = False
        while p.peek()[0] != "eof":
            word = p.take()[1].upper()
            if word == "ALWAYS":
                always = True
            elif word not in ("MONITOR", "IPS", "MMPS"):
                raise VPlusError(f"Invalid SPEED qualifier {word}", name, line)
        return Instr("speed", line, (values[0], always))
    if w == "ACCEL":
        profile = None
        if p.peek()[1] == "(":
            p.take()
            profile = p.expr()
            p.take(")")
        acc = p.expr()
        dec = p.expr() if p.accept(",") else None
        p.done()
        return Instr("accel", line, (profile, acc, dec))
    if w == "DURATION":
        value = p.expr()
        always = p.accept("ALWAYS")
        p.done()
        return Instr("duration", line, (value, always))
    if w == "DELAY":
        value = p.expr()
        p.done()
        return Instr("delay", line, (value,))
    if w == "WAIT":
        cond = p.expr() if p.peek()[0] != "eof" else ("num", 1.0)
        p.done()
        return Instr("wait", line, (cond,))
    if w == "TIMER":
        idx = p.expr()
        p.take("=")
        value = p.expr()
        p.done()
        return Instr("timer", line, (idx, value))
    if w == "TYPE":
        items = []
        if p.peek()[0] != "eof":
            items.append(p.expr())
            while p.accept(","):
                items.append(p.expr())
        return Instr("type", line, tuple(items))
    if w == "CALL":
        kind, prog = p.take()
        if kind != "name":
            raise VPlusError("Program name expected", name, line)
        args: list[Any] = []
        if p.peek()[1] == "(":
            p.take()
            if p.peek()[1] != ")":
                args.append(_call_arg(p))
                while p.accept(","):
                    args.append(_call_arg(p))
            p.take(")")
        p.done()
        return Instr("call", line, (prog.lower(), args))
    if w in ("RETURN", "HALT", "STOP"):
        p.done()
        return Instr("return" if w == "RETURN" else "halt", line)
    if w == "BREAK":
        p.done()
        return Instr("break", line)
    if w == "GOTO":
        kind, lab = p.take()
        if kind != "num":
            raise VPlusError("Label expected", name, line)
        p.done()
        return Instr("goto", line, (int(lab),))
    if w == "TOOL":
        value = p.expr()
        p.done()
        return Instr("tool", line, (value,))
    raise VPlusError(f"Unknown instruction {w}", name, line)


def _call_arg(p: Parser) -> Any:
    # "arr[]" passes a whole array by reference
    kind, val = p.peek()
    if kind == "name" and p.peek(1)[1] == "[" and p.peek(2)[1] == "]":
        p.take()
        p.take()
        p.take()
        return ("arrayref", val.lower())
    return p.expr()
