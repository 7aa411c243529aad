"""tests/durations.json, the measured seconds tests/conftest.py orders the test files by, from
the records of a make test (make test-durations runs this).

    python -m tools.test_durations out/make-test/part1-durations.json out/make-test/part2-durations.json

Each record is what tests/conftest.py writes where RPS_TEST_DURATIONS says (node id -> seconds,
setup to teardown). The table keeps the tests that took MIN_S or longer, to a tenth of a second:
the order only needs the long files to stand out, and a table of every millisecond test would
change with every run. A test missing from it counts as nothing."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "tests" / "durations.json"
MIN_S = 0.5


def table(records: list[dict[str, float]]) -> dict[str, float]:
    """The tests of ``records`` (later records win) that took at least MIN_S, sorted by node id."""
    seconds: dict[str, float] = {}
    for record in records:
        seconds.update(record)
    return {node: round(s, 1) for node, s in sorted(seconds.items()) if s >= MIN_S}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("records", nargs="+", type=Path, help="RPS_TEST_DURATIONS files of one make test")
    ap.add_argument("--out", type=Path, default=TABLE)
    a = ap.parse_args(argv)
    missing = [str(p) for p in a.records if not p.exists()]
    if missing:
        print(f"test_durations: no {', '.join(missing)}: run make test first", file=sys.stderr)
        return 2
    t = table([json.loads(p.read_text()) for p in a.records])
    a.out.write_text(json.dumps(t, indent=1) + "\n")
    print(f"{a.out}: {len(t)} tests of {MIN_S} s or longer, {sum(t.values()):.0f} s in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
