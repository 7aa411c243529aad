"""Opening output files without writing through a planted symbolic link (issue 28, item 3).

A process that opens OUT/gcs.tlog with ``open("wb")`` follows a symlink someone left there and
overwrites whatever it points to (another run's log, a user's file). Every writer of the
stations, the emulator, the simulator and rps-ident opens its files through here instead:
the final file with O_NOFOLLOW, a temporary file with O_EXCL (a fresh name, never an existing
file or link), and a refusal names the file. ``UnsafePath`` is an OSError, so the callers that
already turn an unopenable output into "one line, exit 2" need nothing more.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


class UnsafePath(OSError):
    """An output path is a symbolic link (the operator's or an attacker's doing, not ours)."""


def _refusal(path: Path) -> UnsafePath:
    return UnsafePath(errno.ELOOP, f"{path}: is a symbolic link; refusing to write through it "
                                   f"(remove the link or choose another path)", str(path))


def refuse_symlink(path: str | Path) -> None:
    """UnsafePath when ``path`` is a symbolic link (dangling or not)."""
    p = Path(path)
    if p.is_symlink():
        raise _refusal(p)


def open_for_write(path: str | Path, truncate: bool = True, mode: int = 0o644) -> int:
    """A file descriptor of ``path`` opened for writing, created if missing, never through a
    symlink (O_NOFOLLOW: the kernel refuses it, so no check-then-open race)."""
    p = Path(path)
    flags = os.O_WRONLY | os.O_CREAT | _NOFOLLOW | _CLOEXEC | (os.O_TRUNC if truncate else 0)
    try:
        return os.open(p, flags, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP or p.is_symlink():
            raise _refusal(p) from None
        raise


def open_binary(path: str | Path):
    """An unbuffered binary file object for ``path``, replaced, never through a symlink."""
    return os.fdopen(open_for_write(path), "wb", buffering=0)


def write_atomic(path: str | Path, data: bytes | str) -> None:
    """Write ``data`` to a fresh temporary file beside ``path`` (O_EXCL: a planted file or link
    of that name is never opened), then rename it over ``path``; a crash never leaves half a
    file. Refuses a ``path`` that is a symlink. Raises OSError."""
    p = Path(path)
    refuse_symlink(p)
    raw = data.encode() if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; these are ordinary results to share
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def exclusive_temp(path: str | Path) -> tuple[int, Path]:
    """(fd, name) of a fresh temporary file beside ``path``, created with O_EXCL, for a writer
    that needs a file object (Parquet). The caller renames it over ``path`` or removes it."""
    p = Path(path)
    refuse_symlink(p)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    os.chmod(tmp, 0o644)
    return fd, Path(tmp)
