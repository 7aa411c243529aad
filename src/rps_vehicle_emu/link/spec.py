"""What a netem-style link direction does, as frozen validated data, read from tc or TOML.

Two spellings of the same :class:`NetemSpec`:

* a tc-netem(8) style string, e.g.
  ``"delay 250ms 20ms 25% distribution normal loss 1% duplicate 0.5% reorder 10% 50% gap 5
  corrupt 0.1% rate 1mbit 20 limit 1000"``. Unlike tc, units are REQUIRED: times take
  ``s``/``ms``/``us``/``ns`` (current tc reads a bare number as ns, its man pages say µs or ms),
  rates take ``bit``/``kbit``/``mbit``/``gbit`` (bits/s) or ``bps``/``kbps``/``mbps``/``gbps``
  (BYTES/s, as in tc), and probabilities take a ``%`` sign;
* a TOML-style table (``delay_s``, ``jitter_s``, ``delay_correlation``, ``distribution``,
  ``loss = {kind = "random", p = 0.01, correlation = 0.25}``, ``duplicate = 0.005`` or
  ``{p = ..., correlation = ...}``, ``reorder``, ``gap``, ``corrupt``, ``rate_bps`` (bits/s),
  ``overhead_bytes``, ``limit``). Probabilities in tables are fractions in [0, 1].

Every error is a :class:`ValueError` whose message starts with the offending token or key,
so ``rps_gcs.config_base.loader`` reports it as file/key/reason.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields
from typing import Any, Callable, Literal

__all__ = [
    "Chance",
    "RandomLoss",
    "StateLoss",
    "GilbertElliottLoss",
    "LossModel",
    "NetemSpec",
    "parse_tc",
    "parse_spec",
    "spec_from_dict",
]

Distribution = Literal["uniform", "normal", "pareto", "paretonormal"]
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal", "pareto", "paretonormal")
JITTER_MAX_S = 2.147483647  # tc stores jitter as s32 ns


def _check_fraction(key: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)):
        raise ValueError(f"{key}: expected a number, got {value!r}")
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{key}: must lie in [0, 1], got {value!r}")


@dataclass(frozen=True)
class Chance:
    """An event with probability ``p`` per packet and lag-1 rank correlation ``correlation``."""

    p: float = 0.0
    correlation: float = 0.0

    def validate(self) -> None:
        _check_fraction("p", self.p)
        _check_fraction("correlation", self.correlation)

    def __post_init__(self) -> None:
        self.validate()


@dataclass(frozen=True)
class RandomLoss:
    """``loss random P [CORR]``: each packet is lost with probability ``p``."""

    kind: Literal["random"] = "random"
    p: float = 0.0
    correlation: float = 0.0

    def validate(self) -> None:
        if self.kind != "random":
            raise ValueError(f"kind: expected 'random', got {self.kind!r}")
        _check_fraction("p", self.p)
        _check_fraction("correlation", self.correlation)

    def __post_init__(self) -> None:
        self.validate()

    @property
    def stationary_loss(self) -> float:
        return self.p


@dataclass(frozen=True)
class StateLoss:
    """``loss state p13 [p31 [p32 [p23 [p14]]]]``: netem's 4-state Markov loss model.

    States: 1 good reception, 2 good reception within a burst, 3 burst loss, 4 isolated loss.
    The state entered decides the packet's fate (lost in 3 and 4). tc defaults: p31 = 1 - p13,
    p32 = 0, p23 = 1, p14 = 0 (which makes it Bernoulli loss with probability p13)."""

    kind: Literal["state"] = "state"
    p13: float = 0.0
    p31: float | None = None  # None: 1 - p13, as tc
    p32: float = 0.0
    p23: float = 1.0
    p14: float = 0.0

    def __post_init__(self) -> None:
        if self.p31 is None:
            object.__setattr__(self, "p31", 1.0 - self.p13 if 0.0 <= self.p13 <= 1.0 else self.p13)
        self.validate()

    def validate(self) -> None:
        if self.kind != "state":
            raise ValueError(f"kind: expected 'state', got {self.kind!r}")
        for name in ("p13", "p31", "p32", "p23", "p14"):
            _check_fraction(name, getattr(self, name))
        if self.p13 + self.p14 > 1.0 + 1e-12:
            raise ValueError(f"p14: p13 + p14 must be <= 1, got {self.p13} + {self.p14}")
        if self.p31 + self.p32 > 1.0 + 1e-12:
            raise ValueError(f"p32: p31 + p32 must be <= 1, got {self.p31} + {self.p32}")

    def transition_matrix(self):
        """Row-stochastic matrix P[i, j] = P(next state j+1 | state i+1)."""
        import numpy as np

        p13, p31, p32, p23, p14 = self.p13, self.p31, self.p32, self.p23, self.p14
        return np.array(
            [
                [1 - p13 - p14, 0.0, p13, p14],
                [0.0, 1 - p23, p23, 0.0],
                [p31, p32, 1 - p31 - p32, 0.0],
                [1.0, 0.0, 0.0, 0.0],
            ]
        )

    @property
    def stationary_loss(self) -> float:
        """Long-run fraction of packets lost (time in states 3 and 4)."""
        import numpy as np

        P = self.transition_matrix()
        A = np.vstack([P.T - np.eye(4), np.ones(4)])
        b = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
        pi = np.linalg.lstsq(A, b, rcond=None)[0]
        return float(pi[2] + pi[3])


@dataclass(frozen=True)
class GilbertElliottLoss:
    """``loss gemodel p [r [1-h [1-k]]]``: Gilbert-Elliott two-state loss.

    GOOD -> BAD with probability ``p``, BAD -> GOOD with ``r``; a packet is lost with
    probability ``one_minus_k`` in GOOD and ``one_minus_h`` in BAD, judged on the state before
    the transition (as sch_netem.c). tc defaults: r = 1 - p, 1-h = 1, 1-k = 0 (simple Gilbert)."""

    kind: Literal["gemodel"] = "gemodel"
    p: float = 0.0
    r: float | None = None  # None: 1 - p, as tc
    one_minus_h: float = 1.0
    one_minus_k: float = 0.0

    def __post_init__(self) -> None:
        if self.r is None:
            object.__setattr__(self, "r", 1.0 - self.p if 0.0 <= self.p <= 1.0 else self.p)
        self.validate()

    def validate(self) -> None:
        if self.kind != "gemodel":
            raise ValueError(f"kind: expected 'gemodel', got {self.kind!r}")
        for name in ("p", "r", "one_minus_h", "one_minus_k"):
            _check_fraction(name, getattr(self, name))

    @property
    def stationary_loss(self) -> float:
        if self.p + self.r == 0.0:
            return self.one_minus_k  # never leaves GOOD
        pi_bad = self.p / (self.p + self.r)
        return (1 - pi_bad) * self.one_minus_k + pi_bad * self.one_minus_h


LossModel = RandomLoss | StateLoss | GilbertElliottLoss


@dataclass(frozen=True)
class NetemSpec:
    """One direction of a netem-style link. Defaults: a perfect link (no delay, no loss)."""

    delay_s: float = 0.0
    jitter_s: float = 0.0
    delay_correlation: float = 0.0
    distribution: Distribution = "uniform"
    loss: LossModel | None = None
    duplicate: Chance | None = None
    reorder: Chance | None = None
    gap: int = 1
    corrupt: Chance | None = None
    rate_bps: float | None = None  # bits per second; None: unlimited
    overhead_bytes: int = 0
    limit: int = 1000

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        for key in ("delay_s", "jitter_s"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{key}: expected a finite number, got {v!r}")
        if self.delay_s < 0.0:
            raise ValueError(f"delay_s: must be >= 0, got {self.delay_s!r}")
        if not 0.0 <= self.jitter_s <= JITTER_MAX_S:
            raise ValueError(f"jitter_s: must lie in [0, {JITTER_MAX_S}] s, got {self.jitter_s!r}")
        _check_fraction("delay_correlation", self.delay_correlation)
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution: must be one of {', '.join(DISTRIBUTIONS)}, got {self.distribution!r}")
        if self.distribution != "uniform" and self.jitter_s == 0.0:
            raise ValueError(f"distribution: {self.distribution!r} needs a jitter > 0 (as tc)")
        if self.loss is not None and not isinstance(self.loss, (RandomLoss, StateLoss, GilbertElliottLoss)):
            raise ValueError(f"loss: expected a loss model, got {self.loss!r}")
        for key in ("duplicate", "reorder", "corrupt"):
            v = getattr(self, key)
            if v is not None and not isinstance(v, Chance):
                raise ValueError(f"{key}: expected a Chance, got {v!r}")
        if isinstance(self.gap, bool) or not isinstance(self.gap, int) or self.gap < 1:
            raise ValueError(f"gap: must be an integer >= 1, got {self.gap!r}")
        if self.reorder is not None and self.reorder.p > 0.0 and self.delay_s == 0.0:
            raise ValueError("reorder: reordering needs a delay (as tc): packets skip the delay to overtake")
        if self.rate_bps is not None:
            if isinstance(self.rate_bps, bool) or not isinstance(self.rate_bps, (int, float)):
                raise ValueError(f"rate_bps: expected a number, got {self.rate_bps!r}")
            if not (math.isfinite(self.rate_bps) and self.rate_bps > 0.0):
                raise ValueError(f"rate_bps: must be > 0 bits/s, got {self.rate_bps!r}")
        if isinstance(self.overhead_bytes, bool) or not isinstance(self.overhead_bytes, int):
            raise ValueError(f"overhead_bytes: expected an integer, got {self.overhead_bytes!r}")
        if isinstance(self.limit, bool) or not isinstance(self.limit, int) or self.limit < 1:
            raise ValueError(f"limit: must be an integer >= 1, got {self.limit!r}")

    @property
    def is_perfect(self) -> bool:
        return self == NetemSpec()

    def to_tc(self) -> str:
        """The tc-style string that :func:`parse_tc` reads back into an equal spec."""
        out: list[str] = []
        if self.delay_s or self.jitter_s or self.delay_correlation:
            out += ["delay", _fmt_time(self.delay_s)]
            if self.jitter_s or self.delay_correlation:
                out.append(_fmt_time(self.jitter_s))
            if self.delay_correlation:
                out.append(_fmt_pct(self.delay_correlation))
        if self.distribution != "uniform":
            out += ["distribution", self.distribution]
        loss = self.loss
        if isinstance(loss, RandomLoss):
            out += ["loss", "random", _fmt_pct(loss.p)] + ([_fmt_pct(loss.correlation)] if loss.correlation else [])
        elif isinstance(loss, StateLoss):
            out += ["loss", "state"] + [_fmt_pct(getattr(loss, k)) for k in ("p13", "p31", "p32", "p23", "p14")]
        elif isinstance(loss, GilbertElliottLoss):
            out += ["loss", "gemodel"] + [_fmt_pct(getattr(loss, k)) for k in ("p", "r", "one_minus_h", "one_minus_k")]
        for key in ("duplicate", "reorder", "corrupt"):
            c: Chance | None = getattr(self, key)
            if c is not None:
                out += [key, _fmt_pct(c.p)] + ([_fmt_pct(c.correlation)] if c.correlation else [])
                if key == "reorder" and self.gap != 1:
                    out += ["gap", str(self.gap)]
        if self.rate_bps is not None:
            out += ["rate", f"{self.rate_bps!r}bit"]
            if self.overhead_bytes:
                out.append(str(self.overhead_bytes))
        if self.limit != 1000:
            out += ["limit", str(self.limit)]
        return " ".join(out)


def _fmt_time(t_s: float) -> str:
    return f"{t_s!r}s"


def _fmt_pct(frac: float) -> str:
    return f"{frac * 100.0!r}%"


# ---------------------------------------------------------------------------------------------
# tc-style strings

_TIME_UNITS_S = {
    "s": 1.0, "sec": 1.0, "secs": 1.0,
    "ms": 1e-3, "msec": 1e-3, "msecs": 1e-3,
    "us": 1e-6, "usec": 1e-6, "usecs": 1e-6,
    "ns": 1e-9, "nsec": 1e-9, "nsecs": 1e-9,
}  # fmt: skip
# bits per second per unit; tc: "bit" = bits/s, "bps" = BYTES/s; SI prefixes are 1000, "i" 1024
_RATE_UNITS_BPS = {
    "bit": 1.0, "kbit": 1e3, "mbit": 1e6, "gbit": 1e9, "tbit": 1e12,
    "kibit": 1024.0, "mibit": 1024.0**2, "gibit": 1024.0**3, "tibit": 1024.0**4,
    "bps": 8.0, "kbps": 8e3, "mbps": 8e6, "gbps": 8e9, "tbps": 8e12,
    "kibps": 8 * 1024.0, "mibps": 8 * 1024.0**2, "gibps": 8 * 1024.0**3, "tibps": 8 * 1024.0**4,
}  # fmt: skip
_NUM_RE = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)([A-Za-z%]*)$")
_UNSUPPORTED = {
    "slot": "not supported by rps-netem (no slotting)",
    "ecn": "not supported by rps-netem (UDP datagrams carry no ECN mark here)",
    "seed": "give the seed with --seed or the seed argument, not in the spec",
    "latency": "write 'delay'",
    "drop": "write 'loss'",
}
class _Tokens:
    def __init__(self, text: str):
        self.toks = text.split()
        self.i = 0

    def peek(self) -> str | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def take(self) -> str:
        tok = self.toks[self.i]
        self.i += 1
        return tok


def _err(token: str, reason: str) -> ValueError:
    return ValueError(f"{token!r}: {reason}")


def _split_number(tok: str) -> tuple[float, str] | None:
    m = _NUM_RE.match(tok)
    if not m:
        return None
    return float(m.group(1)), m.group(2)


def _is_number_like(tok: str | None) -> bool:
    return tok is not None and _split_number(tok) is not None


def _time_s(tok: str, what: str) -> float:
    parsed = _split_number(tok)
    if parsed is None:
        raise _err(tok, f"{what} must be a time such as 250ms")
    value, unit = parsed
    if unit == "":
        raise _err(tok, f"{what} needs a unit (s, ms or us): tc's bare numbers are ambiguous")
    scale = _TIME_UNITS_S.get(unit.lower())
    if scale is None:
        raise _err(tok, f"unknown time unit {unit!r} for {what} (use s, ms, us or ns)")
    return value * scale


def _fraction(tok: str, what: str) -> float:
    parsed = _split_number(tok)
    if parsed is None:
        raise _err(tok, f"{what} must be a percentage such as 1%")
    value, unit = parsed
    if unit != "%":
        raise _err(tok, f"{what} needs a '%' sign (e.g. {tok}%)" if unit == ""
                   else f"{what} must be a percentage such as 1%")
    if not 0.0 <= value <= 100.0:
        raise _err(tok, f"{what} must lie in [0%, 100%]")
    return value / 100.0


def _rate_bps(tok: str) -> float:
    parsed = _split_number(tok)
    if parsed is None:
        raise _err(tok, "rate must look like 1mbit or 125kbps")
    value, unit = parsed
    if unit == "":
        raise _err(tok, "rate needs a unit (bit, kbit, mbit, gbit for bits/s; bps, kbps, mbps for bytes/s)")
    scale = _RATE_UNITS_BPS.get(unit.lower())
    if scale is None:
        raise _err(tok, f"unknown rate unit {unit!r} (bit, kbit, mbit, gbit; bps, kbps, mbps = bytes/s)")
    if value <= 0.0:
        raise _err(tok, "rate must be > 0")
    return value * scale


def _integer(tok: str, what: str, minimum: int | None = None) -> int:
    try:
        v = int(tok, 10)
    except ValueError:
        raise _err(tok, f"{what} must be an integer") from None
    if minimum is not None and v < minimum:
        raise _err(tok, f"{what} must be >= {minimum}")
    return v


def _optional_pcts(ts: _Tokens, names: list[str]) -> list[float]:
    out = []
    for name in names:
        tok = ts.peek()
        if not _is_number_like(tok):
            break
        out.append(_fraction(ts.take(), name))
    return out


def parse_tc(text: str) -> NetemSpec:
    """Read a tc-netem(8) style string; raise ValueError naming the offending token."""
    if not isinstance(text, str):
        raise ValueError(f"spec: expected a string, got {type(text).__name__}")
    ts = _Tokens(text)
    kw: dict[str, Any] = {}
    seen: set[str] = set()
    while ts.peek() is not None:
        word = ts.take()
        key = word.lower()
        if key in _UNSUPPORTED:
            raise _err(word, _UNSUPPORTED[key])
        if key not in _OPTIONS:
            raise _err(word, f"unknown keyword (known: {', '.join(_OPTIONS)})")
        if key in seen:
            raise _err(word, "given twice")
        seen.add(key)
        kw.update(_OPTIONS[key](word, ts))
    if "gap" in kw and "reorder" not in kw:
        raise _err("gap", "gap specified without reorder probability (as tc; use 'reorder 100% gap N')")
    if "distribution" in kw and kw.get("jitter_s", 0.0) == 0.0:
        raise _err("distribution", "needs a delay with a jitter, e.g. delay 100ms 10ms (as tc)")
    if "reorder" in kw and kw.get("delay_s", 0.0) == 0.0:
        raise _err("reorder", "needs a delay (as tc): reordered packets skip the delay to overtake")
    try:
        return NetemSpec(**kw)
    except ValueError as exc:  # pragma: no cover - the checks above should catch it first
        raise ValueError(f"{text!r}: {exc}") from None


# ---- one parser per option: (the keyword as written, the tokens after it) -> NetemSpec fields

def _opt_delay(word: str, ts: _Tokens) -> dict[str, Any]:
    if ts.peek() is None:
        raise _err(word, "needs a time, e.g. delay 250ms")
    kw = {"delay_s": _time_s(ts.take(), "delay")}
    if _is_number_like(ts.peek()):
        kw["jitter_s"] = _time_s(ts.take(), "jitter")
        if _is_number_like(ts.peek()):
            kw["delay_correlation"] = _fraction(ts.take(), "delay correlation")
    if kw["delay_s"] < 0:
        raise _err(word, "delay must be >= 0")
    if not 0.0 <= kw.get("jitter_s", 0.0) <= JITTER_MAX_S:
        raise _err(word, f"jitter must lie in [0, {JITTER_MAX_S}] s")
    return kw


def _opt_distribution(word: str, ts: _Tokens) -> dict[str, Any]:
    if ts.peek() is None:
        raise _err(word, f"needs one of {', '.join(DISTRIBUTIONS)}")
    tok = ts.take()
    if tok.lower() not in DISTRIBUTIONS:
        raise _err(tok, f"unknown distribution (known: {', '.join(DISTRIBUTIONS)}; no custom tables)")
    return {"distribution": tok.lower()}


def _opt_loss(word: str, ts: _Tokens) -> dict[str, Any]:
    return {"loss": _parse_loss(word, ts)}


def _opt_chance(word: str, ts: _Tokens) -> dict[str, Any]:
    """duplicate / reorder / corrupt: a probability and an optional correlation."""
    key = word.lower()
    if not _is_number_like(ts.peek()):
        raise _err(word, "needs a probability, e.g. 1%")
    p = _fraction(ts.take(), f"{key} probability")
    rest = _optional_pcts(ts, [f"{key} correlation"])
    return {key: Chance(p, rest[0] if rest else 0.0)}


def _opt_gap(word: str, ts: _Tokens) -> dict[str, Any]:
    if ts.peek() is None:
        raise _err(word, "needs an integer")
    return {"gap": _integer(ts.take(), "gap", 1)}


def _opt_rate(word: str, ts: _Tokens) -> dict[str, Any]:
    if ts.peek() is None:
        raise _err(word, "needs a rate, e.g. rate 1mbit")
    kw: dict[str, Any] = {"rate_bps": _rate_bps(ts.take())}
    tok = ts.peek()
    if tok is not None and _is_number_like(tok):
        kw["overhead_bytes"] = _integer(ts.take(), "rate packet overhead (bytes)")
        if _is_number_like(ts.peek()):
            raise _err(ts.peek(), "rate cellsize/celloverhead are not supported by rps-netem")
    return kw


def _opt_limit(word: str, ts: _Tokens) -> dict[str, Any]:
    if ts.peek() is None:
        raise _err(word, "needs a packet count")
    return {"limit": _integer(ts.take(), "limit", 1)}


# the keywords rps-netem reads, in the order the "unknown keyword" error lists them
_OPTIONS: dict[str, Callable[[str, _Tokens], dict[str, Any]]] = {
    "delay": _opt_delay, "distribution": _opt_distribution, "loss": _opt_loss, "duplicate": _opt_chance,
    "reorder": _opt_chance, "gap": _opt_gap, "corrupt": _opt_chance, "rate": _opt_rate, "limit": _opt_limit,
}


def _parse_loss(word: str, ts: _Tokens):
    tok = ts.peek()
    if tok is None:
        raise _err(word, "needs a probability or a model: loss 1% | loss state ... | loss gemodel ...")
    model = tok.lower()
    if model == "random":
        ts.take()
        tok = ts.peek()
    elif model in ("state", "gemodel"):
        ts.take()
        if not _is_number_like(ts.peek()):
            raise _err(tok, "needs at least one probability")
        if model == "state":
            vals = _optional_pcts(ts, ["p13", "p31", "p32", "p23", "p14"])
            names = ["p13", "p31", "p32", "p23", "p14"]
            cls = StateLoss
        else:
            vals = _optional_pcts(ts, ["p", "r", "1-h", "1-k"])
            names = ["p", "r", "one_minus_h", "one_minus_k"]
            cls = GilbertElliottLoss
        try:
            return cls(**dict(zip(names, vals)))
        except ValueError as exc:
            raise _err(tok, str(exc)) from None
    elif not _is_number_like(tok):
        raise _err(tok, "unknown loss model (random, state, gemodel) or missing probability")
    if tok is None or not _is_number_like(tok):
        raise _err(word, "needs a probability, e.g. loss 1%")
    p = _fraction(ts.take(), "loss probability")
    rest = _optional_pcts(ts, ["loss correlation"])
    return RandomLoss(p=p, correlation=rest[0] if rest else 0.0)


# ---------------------------------------------------------------------------------------------
# TOML-style tables

_LOSS_CLASSES = {"random": RandomLoss, "state": StateLoss, "gemodel": GilbertElliottLoss}


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{key}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise ValueError(f"{key}: must be finite, got {v!r}")
    return float(v)


def _chance_from(key: str, v: Any) -> Chance:
    if isinstance(v, dict):
        unknown = set(v) - {"p", "correlation"}
        if unknown:
            raise ValueError(f"{key}.{sorted(unknown)[0]}: unknown key (known keys: correlation, p)")
        if "p" not in v:
            raise ValueError(f"{key}.p: required key is missing")
        kw = {k: _number(f"{key}.{k}", x) for k, x in v.items()}
    else:
        kw = {"p": _number(key, v)}
    try:
        return Chance(**kw)
    except ValueError as exc:
        field_, _, reason = str(exc).partition(": ")
        raise ValueError(f"{key}.{field_}: {reason}" if isinstance(v, dict) else f"{key}: {reason}") from None


def _loss_from(v: Any):
    if not isinstance(v, dict):
        p = _number("loss", v)
        _check_fraction("loss", p)
        return RandomLoss(p=p)
    kind = v.get("kind", "random")
    cls = _LOSS_CLASSES.get(kind)
    if cls is None:
        raise ValueError(f"loss.kind: must be one of random, state, gemodel, got {kind!r}")
    known = {f.name for f in fields(cls)}
    for k in v:
        if k not in known:
            raise ValueError(f"loss.{k}: unknown key for kind {kind!r} (known keys: {', '.join(sorted(known))})")
    kw = {k: (x if k == "kind" else _number(f"loss.{k}", x)) for k, x in v.items()}
    try:
        return cls(**kw)
    except ValueError as exc:
        field_, _, reason = str(exc).partition(": ")
        raise ValueError(f"loss.{field_}: {reason}") from None


def spec_from_dict(table: dict[str, Any]) -> NetemSpec:
    """Build a spec from a TOML-style table; raise ValueError("key: reason")."""
    if not isinstance(table, dict):
        raise ValueError(f"spec: expected a table, got {type(table).__name__}")
    known = {f.name for f in fields(NetemSpec)}
    kw: dict[str, Any] = {}
    for key, v in table.items():
        if key not in known:
            raise ValueError(f"{key}: unknown key (known keys: {', '.join(sorted(known))})")
        if key in ("delay_s", "jitter_s", "delay_correlation"):
            kw[key] = _number(key, v)
        elif key == "rate_bps":
            kw[key] = None if v is None else _number(key, v)
        elif key in ("gap", "overhead_bytes", "limit"):
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{key}: expected an integer, got {v!r}")
            kw[key] = v
        elif key == "distribution":
            if v not in DISTRIBUTIONS:
                raise ValueError(f"distribution: must be one of {', '.join(DISTRIBUTIONS)}, got {v!r}")
            kw[key] = v
        elif key == "loss":
            kw[key] = None if v is None else _loss_from(v)
        else:  # duplicate, reorder, corrupt
            kw[key] = None if v is None else _chance_from(key, v)
    return NetemSpec(**kw)


def parse_spec(spec: str | dict[str, Any] | NetemSpec) -> NetemSpec:
    """A tc-style string, a TOML-style table, or an already built spec."""
    if isinstance(spec, NetemSpec):
        return spec
    if isinstance(spec, str):
        return parse_tc(spec)
    if isinstance(spec, dict):
        return spec_from_dict(spec)
    raise ValueError(f"spec: expected a tc string or a table, got {type(spec).__name__}")
