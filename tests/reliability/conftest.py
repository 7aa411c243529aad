"""The reliability suite (docs/reliability.md): bad bytes, a hostile link, changing delay,
process faults, a short soak and generated config errors. Real processes on 127.0.0.1 only."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
