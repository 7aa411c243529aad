"""numba's on-disk cache (``cache=True``) is checked per source file: a kernel whose own file did not
change is loaded as compiled, even when a kernel it calls from another file did (then it runs the
old callee). So the cache of this package is kept as one unit: when any kernel source changes
(this package's, or an rps_gcs law module the kernels compile: laws.LAW_MODULES), every cached
kernel of the package is dropped and compiled again."""

from __future__ import annotations

import hashlib
from pathlib import Path

HERE = Path(__file__).resolve().parent
STAMP = "kernel_sources.sha256"


def sources_digest() -> str:
    from rps_sim.fast.laws import LAW_MODULES

    h = hashlib.sha256()
    paths = sorted(HERE.glob("*.py")) + [Path(m.__file__) for m in LAW_MODULES]
    for path in paths:
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def drop_stale_cache(cache_dir: Path = HERE / "__pycache__") -> bool:
    """Remove the package's numba cache files when the sources changed since they were written;
    True when it did. A read-only install leaves things as they are (numba then caches nowhere)."""
    digest = sources_digest()
    stamp = cache_dir / STAMP
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return False
        cache_dir.mkdir(exist_ok=True)
        for path in list(cache_dir.glob("*.nbi")) + list(cache_dir.glob("*.nbc")):
            path.unlink(missing_ok=True)
        stamp.write_text(digest)
    except OSError:
        return False
    return True


KERNELS = ("lanes.lanes_kernel", "lanes.lanes_body")  # the compiled entry points numba caches


def is_warm(cache_dir: Path = HERE / "__pycache__") -> bool:
    """The kernels are cached for the present sources: a run loads them instead of compiling
    (the first run after an install or an update compiles, minutes: docs/performance.md)."""
    stamp = cache_dir / STAMP
    try:
        return (stamp.exists() and stamp.read_text() == sources_digest()
                and all(any(cache_dir.glob(f"{kernel}-*.nbi")) for kernel in KERNELS))
    except OSError:
        return False
