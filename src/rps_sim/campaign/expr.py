"""The tied keys' expressions: ``+ - * /``, parentheses, numbers and names, nothing else.

A tie such as ``"predictor.uplink_delay_s" = "link.uplink_delay_s + delay_error_s"`` is parsed
once, when the spec is read (so a typo is a spec error, not a failed run), into a small tree
that is evaluated per scenario. No ``eval``: the grammar below is all there is.

    expr  := term (("+" | "-") term)*
    term  := unary (("*" | "/") unary)*
    unary := ("-" | "+") unary | atom
    atom  := NUMBER | NAME | "(" expr ")"        NAME: an axis key, dots allowed

A tie whose text holds ``{...}`` is a template instead: each ``{expr}`` is replaced by its value
(``"delay {delay_ms}ms {jitter_ms}ms loss {loss_pct}%"``), for string keys such as link specs.
"""

from __future__ import annotations

import operator
import re
from dataclasses import dataclass
from typing import Any

_TOKEN = re.compile(r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z0-9_.]*)"
                    r"|(?P<op>[-+*/()]))")
# Bounds checked before any work (without them deep parentheses raised RecursionError, a
# 5 000-digit literal a bare ValueError, a {huge int} template an OverflowError, and a tie of
# megabytes took long and a lot of memory): a tie is a line of arithmetic over a few axis keys,
# these are generous.
MAX_TIE_CHARS = 500  # also bounds the tree's depth (a+a+...: one level per operator)
MAX_DEPTH = 32  # nested parentheses and unary signs
MAX_LITERAL_CHARS = 24  # a number's text: 17 significant digits, a point, an exponent
MAX_ABS_VALUE = 1e15  # every literal and every result: beyond it no config value makes sense
_OPS = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}


class ExprError(ValueError):
    """An expression that does not parse (the message says where)."""


def _short(text: str) -> str:
    return repr(text) if len(text) <= 60 else f"{text[:40]!r}... ({len(text)} characters)"


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos, text = [], 0, text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise ExprError(f"unexpected {text[pos:].lstrip()[:1]!r} at character {pos + 1} of {_short(text)}")
        kind = m.lastgroup
        if kind == "num" and len(m.group(kind)) > MAX_LITERAL_CHARS:
            raise ExprError(f"a number of {len(m.group(kind))} characters at character {pos + 1}: "
                            f"at most {MAX_LITERAL_CHARS}")
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


def checked_value(v, where: str):
    """``v`` when it is a finite number within +-MAX_ABS_VALUE, else ExprError."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return v
    if not (-MAX_ABS_VALUE <= v <= MAX_ABS_VALUE):  # also NaN (every comparison is False)
        shown = f"{v:.3g}" if isinstance(v, float) else f"an integer of {len(str(abs(v)))} digits" \
            if abs(v) < 10 ** 4000 else "an integer of more than 4000 digits"
        raise ExprError(f"{where}: {shown} is out of range (at most {MAX_ABS_VALUE:g} in magnitude)")
    return v


class _Parser:
    def __init__(self, text: str):
        self.text, self.toks, self.i, self.depth = text, _tokens(text), 0, 0

    def deeper(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ExprError(f"{_short(self.text)}: nested more than {MAX_DEPTH} deep (parentheses or signs)")

    def peek(self) -> str | None:
        return self.toks[self.i][1] if self.i < len(self.toks) else None

    def take(self) -> tuple[str, str]:
        if self.i >= len(self.toks):
            raise ExprError(f"{self.text!r} ends too early")
        self.i += 1
        return self.toks[self.i - 1]

    def expr(self):
        node = self.term()
        while self.peek() in ("+", "-"):
            node = (self.take()[1], node, self.term())
        return node

    def term(self):
        node = self.unary()
        while self.peek() in ("*", "/"):
            node = (self.take()[1], node, self.unary())
        return node

    def unary(self):
        if self.peek() in ("-", "+"):
            sign = self.take()[1]
            self.deeper()
            node = ("neg", self.unary()) if sign == "-" else self.unary()
            self.depth -= 1
            return node
        return self.atom()

    def atom(self):
        kind, text = self.take()
        if kind == "num":
            value = float(text) if any(c in text for c in ".eE") else int(text)
            return ("num", checked_value(value, f"{_short(self.text)}: the number {text}"))
        if kind == "name":
            return ("name", text)
        if text == "(":
            self.deeper()
            node = self.expr()
            if self.take()[1] != ")":
                raise ExprError(f"{_short(self.text)}: missing ')'")
            self.depth -= 1
            return node
        raise ExprError(f"{self.text!r}: unexpected {text!r}")


def _names(node) -> set[str]:
    if node[0] == "name":
        return {node[1]}
    if node[0] == "num":
        return set()
    return set().union(*(_names(n) for n in node[1:]))


def _eval(node, env: dict[str, Any]):
    kind = node[0]
    if kind == "num":
        return node[1]
    if kind == "name":
        return env[node[1]]
    if kind == "neg":
        return -_eval(node[1], env)
    a, b = _eval(node[1], env), _eval(node[2], env)
    if kind == "/" and b == 0:
        raise ZeroDivisionError(f"division by zero in {node!r}")
    return _OPS[kind](a, b)


@dataclass(frozen=True)
class Expr:
    """A parsed arithmetic expression: ``Expr.parse("a + 2 * b").evaluate({"a": 1, "b": 2}) == 5``."""

    text: str
    tree: tuple

    @classmethod
    def parse(cls, text: str) -> "Expr":
        p = _Parser(text)
        if not p.toks:
            raise ExprError("an empty expression")
        tree = p.expr()
        if p.i != len(p.toks):
            raise ExprError(f"{text!r}: unexpected {p.toks[p.i][1]!r} after a complete expression")
        return cls(text, tree)

    @property
    def names(self) -> set[str]:
        return _names(self.tree)

    def evaluate(self, env: dict[str, Any]):
        for n in self.names:
            if not isinstance(env[n], (int, float)) or isinstance(env[n], bool):
                raise ExprError(f"{self.text!r}: {n} is {env[n]!r}, not a number")
            checked_value(env[n], f"{_short(self.text)}: {n}")
        try:
            return checked_value(_eval(self.tree, env), f"{_short(self.text)}: the result")
        except OverflowError:  # a huge integer divided, or mixed with a float
            raise ExprError(f"{_short(self.text)}: the result is out of range "
                            f"(at most {MAX_ABS_VALUE:g} in magnitude)") from None


def format_number(v: float | int) -> str:
    """A number as a person writes it in a link spec: 250, 2.5, 0.001 (no 250.0, no 1e-03)."""
    return f"{v:.12g}" if abs(v) >= 1e-4 or v == 0 else repr(float(v))


@dataclass(frozen=True)
class Tie:
    """One tied key: a numeric expression, or a template of ``{expr}`` pieces giving a string."""

    text: str
    pieces: tuple  # str literals and Exprs, in order (a numeric tie: one Expr alone)
    template: bool

    @classmethod
    def parse(cls, text: str) -> "Tie":
        if len(text) > MAX_TIE_CHARS:  # before any parsing: the work must not grow with the text
            raise ExprError(f"{len(text)} characters: at most {MAX_TIE_CHARS}")
        if "{" not in text and "}" not in text:
            return cls(text, (Expr.parse(text),), False)
        pieces, pos = [], 0
        for m in re.finditer(r"\{([^{}]*)\}", text):
            pieces += [text[pos:m.start()], Expr.parse(m.group(1))]
            pos = m.end()
        rest = text[pos:]
        if "{" in rest or "}" in rest or any("{" in p or "}" in p for p in pieces if isinstance(p, str)):
            raise ExprError(f"{text!r}: unbalanced braces")
        return cls(text, tuple(p for p in pieces + [rest] if p != ""), True)

    @property
    def names(self) -> set[str]:
        return set().union(*(p.names for p in self.pieces if isinstance(p, Expr)))

    def evaluate(self, env: dict[str, Any]):
        if not self.template:
            v = self.pieces[0].evaluate(env)
            return round(v, 12) if isinstance(v, float) else v  # 0.15, not 0.15000000000000002
        return "".join(p if isinstance(p, str) else format_number(p.evaluate(env)) for p in self.pieces)
