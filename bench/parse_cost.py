"""What the station's MAVLink endpoint spends on each kind of bad datagram (pure, no sockets).

    .venv/bin/python bench/parse_cost.py [--n 20000] [--seed 12]

The mix of tests/support/badbytes.py (the live bad-bytes test's flood: random bytes, bit
flips, truncations, bad CRC or length, unknown ids, oversized, mixed v1/v2, strangers' valid
frames, empty) fed one datagram at a time to ``GcsEndpoint.receive`` as the station reads them;
the wall time of each call by kind. Prints a JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict

import _repo  # noqa: F401  (the repository root on sys.path: tests.support)
from rps_gcs.mavlink.endpoint import GcsEndpoint
from tests.support.badbytes import bad_datagrams


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=12)
    a = ap.parse_args()
    datagrams = bad_datagrams(a.n, seed=a.seed, peer_sysid=1)
    ep = GcsEndpoint(target_system=1)
    per: dict[str, list[float]] = defaultdict(list)
    t0 = time.perf_counter()
    for kind, data in datagrams:
        t = time.perf_counter()
        ep.receive(0.0, data)
        per[kind].append(time.perf_counter() - t)
    total = time.perf_counter() - t0
    out = {"n": a.n, "mean_us": round(total / a.n * 1e6, 1),
           "by_kind_us": {k: {"n": len(v), "mean": round(sum(v) / len(v) * 1e6, 1), "max": round(max(v) * 1e6, 1)}
                          for k, v in sorted(per.items())}}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
