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
_OPS = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}


class ExprError(ValueError):
    """An expression that does not parse (the message says where)."""


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos, text = [], 0, text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise ExprError(f"unexpected {text[pos:].lstrip()[:1]!r} at character {pos + 1} of {text!r}")
        kind = m.lastgroup
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


class _Parser:
    def __init__(self, text: str):
        self.text, self.toks, self.i = text, _tokens(text), 0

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
            return ("neg", self.unary()) if sign == "-" else self.unary()
        return self.atom()

    def atom(self):
        kind, text = self.take()
        if kind == "num":
            return ("num", float(text) if any(c in text for c in ".eE") else int(text))
        if kind == "name":
            return ("name", text)
        if text == "(":
            node = self.expr()
            if self.take()[1] != ")":
                raise ExprError(f"{self.text!r}: missing ')'")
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
        return _eval(self.tree, env)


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
