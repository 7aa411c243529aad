"""Process-level settings for the real-time processes (rps-gcs, rps-emu, rps-netem).

- ``single_threaded_blas`` (always, before numpy is imported): OpenBLAS's worker threads
  busy-wait between calls; the control loop's many tiny matrix products kept one spinning all
  the time: rps-gcs used 111 % of a core with the default and 17 % with one BLAS thread.
- ``enter_realtime`` (opt-in, ``--realtime [PRIORITY]``, after start-up, before the hot loop):
  SCHED_FIFO (or SCHED_RR) for the calling thread and the threads it starts later, every page
  locked in RAM (mlockall), the start-up heap frozen out of the garbage collector's scans, and
  a kernel watchdog against a runaway loop. Where the privilege is missing it says so in one
  line and the process runs on at normal priority.

Watchdog: RLIMIT_RTTIME bounds the CPU time a real-time thread may take without blocking. The
loops here block on every tick or packet, so a thread that passes the soft limit is a runaway:
the kernel sends SIGXCPU and the handler drops the process back to SCHED_OTHER (and says so);
if the handler cannot run (stuck in C), the hard limit kills the process. Beside it, the
kernel's RT throttling (sched_rt_runtime_us < sched_rt_period_us) keeps 5 % of each CPU for
normal tasks by default; ``enter_realtime`` reads it and warns when it is off.
"""

from __future__ import annotations

import argparse
import asyncio
import ctypes
import ctypes.util
import gc
import os
import resource
import selectors
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Coroutine

DEFAULT_PRIORITY = 20  # above every SCHED_OTHER task, below the kernel's threaded IRQs (50)
WATCHDOG_SOFT_S = 0.5  # RT CPU time without blocking before SIGXCPU demotes the process
WATCHDOG_HARD_S = 2.0  # ... before the kernel kills it (the handler could not run)
BLOCK_EVERY_S = 0.1  # a busy loop blocks at least this often (BlockingSelector), well inside the soft limit
YIELD_S = 50e-6  # ... for this long
RUSAGE_THREAD = getattr(resource, "RUSAGE_THREAD", resource.RUSAGE_SELF)
MCL_CURRENT, MCL_FUTURE, MCL_ONFAULT = 1, 2, 4
CAP_IPC_LOCK = 14
POLICIES = {"fifo": os.SCHED_FIFO, "rr": os.SCHED_RR}
POLICY_NAMES = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR",
                os.SCHED_BATCH: "SCHED_BATCH", os.SCHED_IDLE: "SCHED_IDLE"}


def single_threaded_blas() -> None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


@dataclass(frozen=True)
class RealtimeRequest:
    """What ``--realtime`` asked for."""

    priority: int = DEFAULT_PRIORITY
    policy: str = "fifo"  # "fifo" | "rr"
    watchdog_soft_s: float = WATCHDOG_SOFT_S
    watchdog_hard_s: float = WATCHDOG_HARD_S
    freeze_gc: bool = True


class BlockingSelector(selectors.SelectSelector):
    """``select()`` with float timeouts that also makes sure the thread blocks now and then.

    A loop that is merely busy (a flood to read, ticks already due because the host kept it
    waiting) polls with a zero timeout on every turn and never blocks, so RLIMIT_RTTIME counts
    its CPU time as one stretch and the watchdog took it for a runaway: a fuzzed rps-gcs was put
    back at SCHED_OTHER mid-flight and then starved by its real-time neighbours. Here, when the
    thread has not blocked (no voluntary context switch) for ``block_every_s``, the next turn
    sleeps ``yield_s`` first: a blocking call, which resets the count. Only code that never
    returns to the loop (the runaway the watchdog is for) still reaches the limit."""

    def __init__(self, block_every_s: float = BLOCK_EVERY_S, yield_s: float = YIELD_S,
                 clock: Callable[[], float] = time.monotonic):
        super().__init__()
        self.block_every_s, self.yield_s, self.clock = block_every_s, yield_s, clock
        self.forced_blocks = 0  # turns that slept because the loop had not blocked
        self._checked_s, self._switches = clock(), _voluntary_switches()

    def select(self, timeout=None):
        now = self.clock()
        if now - self._checked_s >= self.block_every_s:
            switches = _voluntary_switches()
            if switches == self._switches:
                time.sleep(self.yield_s)
                self.forced_blocks += 1
                switches = _voluntary_switches()
            self._checked_s, self._switches = now, switches
        return super().select(timeout)


def _voluntary_switches() -> int:
    """How often this thread has blocked (``ru_nvcsw``)."""
    return resource.getrusage(RUSAGE_THREAD).ru_nvcsw


def precise_event_loop() -> asyncio.AbstractEventLoop:
    """An asyncio loop on a :class:`BlockingSelector` (``select()``): float timeouts. The default
    epoll selector rounds every timeout up to a whole millisecond, which alone puts ~0.5-1 ms on
    each deadline (docs/link-performance.md); select() is fine for the few sockets a process here
    has."""
    return asyncio.SelectorEventLoop(BlockingSelector())


def run_loop(main: Coroutine[Any, Any, Any], realtime: RealtimeRequest | None) -> Any:
    """``asyncio.run(main)``, on the precise loop in the real-time mode."""
    if realtime is None:
        return asyncio.run(main)
    with asyncio.Runner(loop_factory=precise_event_loop) as runner:
        return runner.run(main)


def _priority(text: str) -> int:
    try:
        p = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer priority") from None
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not lo <= p <= hi:
        raise argparse.ArgumentTypeError(f"priority must lie in [{lo}, {hi}], got {p}")
    return p


def add_realtime_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--realtime", nargs="?", type=_priority, const=DEFAULT_PRIORITY, default=None,
                        metavar="PRIORITY",
                        help=f"real-time mode: SCHED_FIFO at PRIORITY (default {DEFAULT_PRIORITY}), memory locked, "
                             "GC frozen after start-up; needs root or CAP_SYS_NICE (else: a warning, normal "
                             "priority). See docs/performance.md")
    parser.add_argument("--realtime-policy", choices=sorted(POLICIES), default="fifo",
                        help="with --realtime: SCHED_FIFO (default) or SCHED_RR")


def realtime_request(args: argparse.Namespace) -> RealtimeRequest | None:
    if args.realtime is None:
        return None
    return RealtimeRequest(priority=args.realtime, policy=args.realtime_policy)


def _has_capability(bit: int) -> bool:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("CapEff:"):
                    return bool(int(line.split()[1], 16) >> bit & 1)
    except OSError:
        pass
    return False


def rt_throttle() -> dict:
    """The kernel's RT throttling: RT tasks get at most runtime_us of each period_us per CPU
    (runtime_us = -1: no limit, a runaway RT loop can take a CPU entirely)."""
    out = {}
    for key in ("sched_rt_runtime_us", "sched_rt_period_us"):
        try:
            with open(f"/proc/sys/kernel/{key}") as f:
                out[key] = int(f.read().strip())
        except (OSError, ValueError):
            out[key] = None
    rt, period = out["sched_rt_runtime_us"], out["sched_rt_period_us"]
    out["on"] = rt is not None and period is not None and 0 <= rt < period
    return out


class RealtimeMode:
    """What the process runs with; ``as_dict`` reads the scheduler back each time it is called
    (after a watchdog demotion it says SCHED_OTHER)."""

    def __init__(self, request: RealtimeRequest | None):
        self.request = request
        self.memory_locked = False
        self.gc_frozen_objects = 0
        self.watchdog = False
        self.watchdog_fired = 0
        self.warnings: list[str] = []

    @property
    def policy(self) -> str:
        return POLICY_NAMES.get(os.sched_getscheduler(0), str(os.sched_getscheduler(0)))

    @property
    def in_effect(self) -> bool:
        return self.policy in ("SCHED_FIFO", "SCHED_RR")

    def as_dict(self) -> dict:
        r = self.request
        return {"requested": None if r is None else f"{POLICY_NAMES[POLICIES[r.policy]]} {r.priority}",
                "in_effect": self.in_effect, "policy": self.policy,
                "priority": os.sched_getparam(0).sched_priority, "memory_locked": self.memory_locked,
                "gc_frozen_objects": self.gc_frozen_objects, "watchdog": self.watchdog,
                "watchdog_fired": self.watchdog_fired, "rt_throttle": rt_throttle(), "warnings": list(self.warnings)}

    def line(self) -> str:
        """One line for the console: what is in effect."""
        d = self.as_dict()
        if not d["in_effect"]:
            return f"real-time mode: off ({d['policy']}" + (f"; asked for {d['requested']})" if d["requested"] else ")")
        thr = d["rt_throttle"]
        guard = (f"RT throttling {thr['sched_rt_runtime_us']}/{thr['sched_rt_period_us']} us" if thr["on"]
                 else "RT throttling OFF")
        return (f"real-time mode: {d['policy']} {d['priority']}, "
                f"memory {'locked' if d['memory_locked'] else 'NOT locked'}"
                f", {d['gc_frozen_objects']} objects frozen out of the GC, {guard}"
                + (f", watchdog RLIMIT_RTTIME {self.request.watchdog_soft_s:g}/{self.request.watchdog_hard_s:g} s"
                   if self.watchdog else ""))

    # -- the steps ------------------------------------------------------------------------------
    def _schedule(self) -> None:
        r = self.request
        try:
            os.sched_setscheduler(0, POLICIES[r.policy], os.sched_param(r.priority))
        except PermissionError:
            limit = resource.getrlimit(resource.RLIMIT_RTPRIO)[0]
            self.warnings.append(f"{POLICY_NAMES[POLICIES[r.policy]]} {r.priority} not permitted (needs root, "
                                 f"CAP_SYS_NICE or RLIMIT_RTPRIO >= {r.priority}; it is {limit}): "
                                 "running at normal priority")
        except OSError as exc:
            self.warnings.append(f"sched_setscheduler: {exc.strerror or exc}: running at normal priority")

    def _arm_watchdog(self) -> None:
        r = self.request
        soft, hard = int(r.watchdog_soft_s * 1e6), int(r.watchdog_hard_s * 1e6)
        try:
            resource.setrlimit(resource.RLIMIT_RTTIME, (soft, hard))
            signal.signal(signal.SIGXCPU, self._on_sigxcpu)
            self.watchdog = True
        except (AttributeError, OSError, ValueError) as exc:  # not Linux, a lower hard limit, not the main thread
            self.warnings.append(f"no RLIMIT_RTTIME watchdog ({exc})")

    def _on_sigxcpu(self, signum, frame) -> None:
        """A real-time thread ran the soft limit without blocking: a runaway. Back to normal
        priority: a busy loop at SCHED_OTHER shares the CPU instead of starving the host."""
        self.watchdog_fired += 1
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass
        try:
            print(f"{os.path.basename(sys.argv[0])}: real-time watchdog: a real-time thread ran "
                  f"{self.request.watchdog_soft_s:g} s without blocking: back to SCHED_OTHER", file=sys.stderr,
                  flush=True)
        except RuntimeError:  # the signal came in the middle of a write to stderr (reentrant call)
            pass

    def _lock_memory(self) -> None:
        # without CAP_IPC_LOCK, MCL_FUTURE under a finite RLIMIT_MEMLOCK makes later allocations
        # fail once the limit is reached: lock only where it cannot turn into a MemoryError
        soft = resource.getrlimit(resource.RLIMIT_MEMLOCK)[0]
        if not _has_capability(CAP_IPC_LOCK) and soft != resource.RLIM_INFINITY:
            self.warnings.append(f"memory not locked (needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK; it is "
                                 f"{soft // 1024} KiB)")
            return
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        # MCL_ONFAULT: lock what is resident and every page once touched, not the address space
        # mapped but never used (with Rerun loaded, locking all of it made rps-gcs many times
        # larger and slow to start: docs/performance.md, "Real-time mode")
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) != 0:
            self.warnings.append(f"mlockall: {os.strerror(ctypes.get_errno())}: memory not locked")
        else:
            self.memory_locked = True

    def _freeze_gc(self) -> None:
        # the start-up heap (modules, config, the models, the sockets) moves to the permanent
        # generation: the full collections of the hot loop no longer scan it
        gc.collect()
        gc.freeze()
        self.gc_frozen_objects = gc.get_freeze_count()


def enter_realtime(request: RealtimeRequest | None, warn: Callable[[str], None] | None = None) -> RealtimeMode:
    """Apply ``request`` to the calling process (None: nothing, the scheduler is still read back
    for the report). Never raises for a missing privilege: ``warn`` gets one line saying what
    was not done, and the process runs on."""
    mode = RealtimeMode(request)
    if request is None:
        return mode
    # the long steps first, at normal priority: mlockall faults in every mapped page (with Rerun
    # loaded that took long enough to trip the watchdog when it ran at SCHED_FIFO)
    mode._lock_memory()
    if request.freeze_gc:
        mode._freeze_gc()
    mode._schedule()
    if mode.in_effect:
        mode._arm_watchdog()
        throttle = rt_throttle()
        if not throttle["on"]:
            mode.warnings.append(f"RT throttling is off (/proc/sys/kernel/sched_rt_runtime_us = "
                                 f"{throttle['sched_rt_runtime_us']} of sched_rt_period_us = "
                                 f"{throttle['sched_rt_period_us']}): only the watchdog stands between a runaway "
                                 f"loop and a starved host")
    if mode.warnings and warn is not None:
        warn("warning: --realtime: " + "; ".join(mode.warnings))
    return mode
