"""A netem-style link direction: delay, jitter, loss, duplication, reordering, corruption,
rate and queue limit, as a pure model (sans-I/O).

Same interface as :class:`rps_vehicle_emu.link.delay.FixedDelay`: ``send(now_s, packet)``,
``poll(now_s) -> [(deliver_at_s, packet), ...]`` in delivery order, ``next_delivery_s()``,
``len()``. It never reads a clock; randomness comes from seeded numpy Generators.

Per packet, in sch_netem.c's order: duplicate draw -> loss draw -> corrupt -> limit check ->
reorder-or-delay -> rate -> time-sorted queue. Semantics follow tc-netem(8)/sch_netem.c
(see docs/netem.md), including:

* ``delay μ σ``: the default distribution is **uniform** on [μ-σ, μ+σ) (as the kernel; old
  man pages wrongly said normal). ``normal`` is μ + σ·z clipped at ±4σ; ``pareto`` is
  μ + σ·t with t = ((1-u)^(-1/3) - 1.5)·4/3 clipped at +4 (iproute2's pareto table,
  α = 3); ``paretonormal`` is μ + σ·(z + 3·t)/4 at the same quantile (iproute2 averages
  the two tables per quantile; it is not a mixture), clipped at ±4. We evaluate these
  quantile functions exactly instead of looking up 4096-entry tables.
* A negative sampled delay sends the packet at once (``deliver_at = now``), never earlier.
* ``reorder P gap N``: once N-1 packets have taken the delay path, a packet is sent
  immediately with probability P (no delay, no rate), and the counter restarts.
* ``rate``: FIFO serialisation, ``tts = max(last tts, now + delay) + (len + overhead)·8/rate``,
  so a rate keeps packets in order even with jitter. Without a rate the queue is sorted
  by send time, so jitter larger than the packet spacing reorders packets (as netem).
* ``limit N``: a packet arriving while N packets are held is dropped.

Deliberate deviations from the kernel:

* **Correlation is real.** The kernel's ``get_crandom`` averages a fresh uniform with the
  previous one: its output bunches near 0.5 (``loss 1% 25%`` loses almost nothing) and the
  delay lookups use the low bits, so delays show no autocorrelation at all. Here every
  correlated draw is an AR(1) Gaussian copula: z_k = ρ_g·z_{k-1} + √(1-ρ_g²)·e_k with
  e_k ~ N(0, 1), u_k = Φ(z_k). The marginal stays exactly U(0, 1) (so loss rates and delay
  distributions are as configured) and the lag-1 rank (Spearman) correlation of u is the
  configured ρ (ρ_g = 2·sin(πρ/6)). For the uniform delay distribution that is also the
  Pearson correlation of the delays; for normal delays it is within 0.02 of ρ.
* **One stream per impairment and direction.** Each of delay, loss, duplicate, reorder and
  corrupt (and the duplicate copies' own loss, delay and corrupt draws) has its own
  Generator, derived from ``SeedSequence(seed, spawn_key=(crc32(direction), crc32(name)))``.
  Turning duplication on leaves the original packets' loss, delay and corruption decisions
  unchanged; the kernel shares one PRNG, so there it changes everything.
* **Duplicates.** As the kernel, the copy gets its own loss and delay draws, is never
  duplicated again, and is queued before the original (so it may overtake it); if the
  duplicate and the loss draws both hit, one copy is still sent. Unlike the kernel, the
  copy runs its own instance of the loss process (a separate Markov chain for state /
  gemodel losses) and never takes the reorder path (it does not advance the gap counter).
* **Corruption** flips one random bit of a ``bytes`` packet. The kernel does this after
  the UDP checksum is computed, so the receiving stack drops the datagram; a user-space
  relay re-sends the corrupted payload with a fresh checksum, so the receiver's MAVLink
  CRC is what catches it. Non-bytes (or empty) packets pass through unchanged, counted in
  ``corrupt_skipped``.
* No ``slot``, ``ecn``, custom distribution tables or rate cell sizes.
"""

from __future__ import annotations

import heapq
import math
import zlib
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .spec import Chance, GilbertElliottLoss, NetemSpec, RandomLoss, StateLoss, parse_spec

__all__ = ["NetemLink", "Decision", "stream_generator", "COUNTERS"]

EPS_S = 1e-9  # same round-off allowance as FixedDelay
_BLOCK = 256  # draws per numpy call: one scalar numpy call costs about a microsecond
_SQRT1_2 = 1.0 / math.sqrt(2.0)
MAX_QUEUED_BYTES = 16 << 20  # per direction
COUNTERS = ("sent", "delivered", "lost", "duplicated", "reordered", "corrupted", "corrupt_skipped", "dropped_limit")


def stream_generator(seed: int, direction: str, name: str) -> np.random.Generator:
    """The Generator for one impairment of one direction: independent of every other."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    key = (zlib.crc32(direction.encode()), zlib.crc32(name.encode()))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=key)))


class _Block:
    """Scalar draws from one Generator, fetched a block at a time (same sequence either way)."""

    __slots__ = ("_fill", "_buf", "_i")

    def __init__(self, fill: Callable[[int], np.ndarray]):
        self._fill = fill
        self._buf: list[float] = []
        self._i = 0

    def __call__(self) -> float:
        if self._i >= len(self._buf):
            self._buf = self._fill(_BLOCK).tolist()
            self._i = 0
        v = self._buf[self._i]
        self._i += 1
        return v


class CopulaUniform:
    """AR(1) Gaussian copula: uniforms with exact U(0,1) marginals and lag-1 rank
    correlation ``rho`` (0 gives independent uniforms)."""

    __slots__ = ("_normal", "_a", "_b", "_z")

    def __init__(self, rng: np.random.Generator, rho: float):
        if not 0.0 <= rho <= 1.0:
            raise ValueError(f"correlation: must lie in [0, 1], got {rho!r}")
        self._normal = _Block(rng.standard_normal)
        a = 2.0 * math.sin(math.pi * rho / 6.0)  # Spearman rho_s = (6/pi) asin(a/2)
        self._a = min(a, 1.0)
        self._b = math.sqrt(max(0.0, 1.0 - self._a * self._a))
        self._z: float | None = None

    def normal(self) -> float:
        """The next correlated standard normal z (u = Phi(z))."""
        e = self._normal()
        z = e if self._z is None else self._a * self._z + self._b * e
        self._z = z
        return z

    def __call__(self) -> float:
        return 0.5 * math.erfc(-self.normal() * _SQRT1_2)


def _pareto_t(upper_tail: float) -> float:
    """iproute2 pareto table value at quantile 1 - upper_tail (alpha 3, clipped at +4)."""
    if upper_tail <= 0.0:
        return 4.0
    return min((upper_tail ** (-1.0 / 3.0) - 1.5) * (4.0 / 3.0), 4.0)


class _Delay:
    """Samples the per-packet delay in seconds (may be negative before clamping)."""

    def __init__(self, spec: NetemSpec, rng: np.random.Generator):
        self.mu = spec.delay_s
        self.sigma = spec.jitter_s
        self.dist = spec.distribution
        self._u = CopulaUniform(rng, spec.delay_correlation) if self.sigma > 0.0 else None

    def __call__(self) -> float:
        if self._u is None:
            return self.mu
        if self.dist == "uniform":
            return self.mu + self.sigma * (2.0 * self._u() - 1.0)
        z = self._u.normal()
        if self.dist == "normal":
            t = min(max(z, -4.0), 4.0)
        else:
            upper = 0.5 * math.erfc(z * _SQRT1_2)  # 1 - Phi(z) without cancellation
            tp = _pareto_t(upper)
            t = tp if self.dist == "pareto" else min(max((z + 3.0 * tp) / 4.0, -4.0), 4.0)
        return self.mu + self.sigma * t


class _Loss:
    """One instance of the configured loss process; ``__call__`` -> True when lost."""

    def __init__(self, model, rng: np.random.Generator):
        self.model = model
        self.state = 1
        if isinstance(model, RandomLoss):
            self._u = CopulaUniform(rng, model.correlation)
        else:
            self._u = _Block(rng.random)

    def __call__(self) -> bool:
        m = self.model
        if isinstance(m, RandomLoss):
            return m.p > 0.0 and self._u() < m.p
        if isinstance(m, StateLoss):
            return self._state_step(m)
        return self._ge_step(m)

    def _state_step(self, m: StateLoss) -> bool:
        r = self._u()
        s = self.state
        if s == 1:
            s = 4 if r < m.p14 else 3 if r < m.p13 + m.p14 else 1
        elif s == 2:
            s = 3 if r < m.p23 else 2
        elif s == 3:
            s = 2 if r < m.p32 else 1 if r < m.p31 + m.p32 else 3
        else:
            s = 1
        self.state = s
        return s >= 3  # the state entered decides

    def _ge_step(self, m: GilbertElliottLoss) -> bool:
        good = self.state == 1
        if good:
            if self._u() < m.p:
                self.state = 2
            return self._u() < m.one_minus_k  # judged on the state before the transition
        if self._u() < m.r:
            self.state = 1
        return self._u() < m.one_minus_h


class _Chance:
    __slots__ = ("p", "_u")

    def __init__(self, c: Chance, rng: np.random.Generator):
        self.p = c.p
        self._u = CopulaUniform(rng, c.correlation)

    def __call__(self) -> bool:
        return self._u() < self.p


class _Copy:
    """The draws one copy (original or duplicate) of a packet takes after duplication."""

    def __init__(self, spec: NetemSpec, seed: int, direction: str, prefix: str):
        def gen(name: str) -> np.random.Generator:
            return stream_generator(seed, direction, prefix + name)

        self.loss = _Loss(spec.loss, gen("loss")) if spec.loss is not None else None
        self.delay = _Delay(spec, gen("delay"))
        self.corrupt = _Chance(spec.corrupt, gen("corrupt")) if spec.corrupt is not None else None
        rng_bit = gen("corrupt_bit")
        self.bit = _Block(rng_bit.random)


@dataclass(frozen=True)
class Decision:
    """What happened to one copy of one sent packet (for tests, traces and debugging)."""

    index: int  # which send() this came from, 0-based
    copy: int  # 0 the original, 1 the duplicate
    now_s: float
    lost: bool  # a loss draw hit this copy
    dropped_limit: bool
    reordered: bool
    corrupted: bool
    deliver_at_s: float | None  # None when lost or dropped


class NetemLink:
    """One direction of a netem-style link.

    ``NetemLink(spec, seed=0, direction="uplink", trace=False)``; ``spec`` may be a
    :class:`NetemSpec`, a tc-style string or a TOML-style table. ``trace=True`` keeps a
    :class:`Decision` per packet copy in ``self.trace``.
    """

    def __init__(self, spec: NetemSpec | str | dict, seed: int = 0, direction: str = "uplink", trace: bool = False,
                 max_queued_bytes: int | None = None):
        self.spec = parse_spec(spec)
        # tc's limit counts packets: 20 000 junk datagrams of 65 kB are 1.3 GB. A byte budget
        # on top (not in tc-netem; a packet over it counts as dropped_limit) bounds memory.
        self.max_queued_bytes = MAX_QUEUED_BYTES if max_queued_bytes is None else max_queued_bytes
        self.queued_bytes = 0
        self.seed = seed
        self.direction = str(direction)
        s = self.spec
        self._orig = _Copy(s, seed, self.direction, "")
        self._dup_copy = _Copy(s, seed, self.direction, "dup_") if s.duplicate is not None else None
        self._dup = _Chance(s.duplicate, stream_generator(seed, self.direction, "duplicate")) if s.duplicate else None
        self._reorder = _Chance(s.reorder, stream_generator(seed, self.direction, "reorder")) if s.reorder else None
        self._gap_counter = 0
        self._rate_bits_per_s = s.rate_bps
        self._last_tts = -math.inf
        self._heap: list[tuple[float, int, Any]] = []
        self._seq = 0  # tie-break: equal times leave in arrival order
        self._index = 0
        self.trace: list[Decision] | None = [] if trace else None
        self.sent = 0
        self.delivered = 0
        self.lost = 0
        self.duplicated = 0
        self.reordered = 0
        self.corrupted = 0
        self.corrupt_skipped = 0
        self.dropped_limit = 0

    # -- interface shared with FixedDelay -------------------------------------------------
    def send(self, now_s: float, packet: Any) -> None:
        """Offer a packet to the link at time ``now_s``."""
        index = self._index
        self._index += 1
        self.sent += 1
        dup = self._dup is not None and self._dup()
        lost = self._orig.loss is not None and self._orig.loss()
        if dup:
            self.duplicated += 1
            # as the kernel: with both draws hit one copy is still sent, without a new loss draw
            dup_lost = (not lost) and self._dup_copy.loss is not None and self._dup_copy.loss()
            if dup_lost:
                self.lost += 1
                self._record(index, 1, now_s, True, False, False, False, None)
            else:
                self._enqueue(now_s, packet, self._dup_copy, index, 1, may_reorder=False)
        if lost:
            self.lost += 1
            self._record(index, 0, now_s, True, False, False, False, None)
        else:
            self._enqueue(now_s, packet, self._orig, index, 0, may_reorder=True)

    def poll(self, now_s: float) -> list[tuple[float, Any]]:
        """Packets due by ``now_s``, as ``(deliver_at_s, packet)`` in delivery order."""
        out = []
        h = self._heap
        while h and h[0][0] <= now_s + EPS_S:
            t, _, pkt = heapq.heappop(h)
            out.append((t, pkt))
            self.queued_bytes -= _size_bytes(pkt)
        self.delivered += len(out)
        return out

    def next_delivery_s(self) -> float | None:
        return self._heap[0][0] if self._heap else None

    def __len__(self) -> int:
        return len(self._heap)

    # -- introspection ----------------------------------------------------------------------
    def counters(self) -> dict[str, int]:
        return {name: getattr(self, name) for name in COUNTERS} | {"queued": len(self._heap)}

    def __repr__(self) -> str:
        return f"NetemLink({self.spec.to_tc()!r}, seed={self.seed}, direction={self.direction!r})"

    # -- internals --------------------------------------------------------------------------
    def _record(self, index, copy, now_s, lost, dropped, reordered, corrupted, at) -> None:
        if self.trace is not None:
            self.trace.append(Decision(index, copy, now_s, lost, dropped, reordered, corrupted, at))

    def _enqueue(self, now_s: float, packet: Any, draws: _Copy, index: int, copy: int, may_reorder: bool) -> None:
        corrupted = False
        if draws.corrupt is not None and draws.corrupt():
            packet, corrupted = self._flip_bit(packet, draws)
        size = _size_bytes(packet)
        if len(self._heap) >= self.spec.limit or self.queued_bytes + size > self.max_queued_bytes:
            self.dropped_limit += 1
            self._record(index, copy, now_s, False, True, False, corrupted, None)
            return
        s = self.spec
        reordered = False
        if may_reorder and self._reorder is not None and self._gap_counter >= s.gap - 1 and self._reorder():
            reordered = True
            self._gap_counter = 0
            self.reordered += 1
            at = now_s  # sent at once: no delay, no rate
        else:
            if may_reorder:
                self._gap_counter += 1
            at = now_s + max(0.0, draws.delay())  # a negative sampled delay sends it at once
            if self._rate_bits_per_s is not None:
                wire = size + s.overhead_bytes
                at = max(self._last_tts, at) + max(0, wire) * 8.0 / self._rate_bits_per_s
                self._last_tts = at
        heapq.heappush(self._heap, (at, self._seq, packet))
        self.queued_bytes += size
        self._seq += 1
        self._record(index, copy, now_s, False, False, reordered, corrupted, at)

    def _flip_bit(self, packet: Any, draws: _Copy) -> tuple[Any, bool]:
        if isinstance(packet, (bytes, bytearray)) and len(packet) > 0:
            bit = min(int(draws.bit() * len(packet) * 8), len(packet) * 8 - 1)
            buf = bytearray(packet)
            buf[bit >> 3] ^= 1 << (bit & 7)
            self.corrupted += 1
            return (bytes(buf) if isinstance(packet, bytes) else buf), True
        self.corrupt_skipped += 1
        return packet, False


def _size_bytes(packet: Any) -> int:
    try:
        return len(packet)
    except TypeError:
        return 0
