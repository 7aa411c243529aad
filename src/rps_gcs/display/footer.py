"""The footer (the chunk manifest that ``rerun rrd verify`` and random-access readers want) of a
station recording, written when the run ends.

A live FileSink with ``write_footer=True`` keeps the manifest in the station's memory until
close: +50 KiB/s at the station's logging rate, ~175 MiB an hour (bench/rrd_footer_memory.py,
docs/reliability.md). So the station records without it, its memory flat, and at the end
``rerun rrd migrate`` rewrites the file with one in a child process (Rerun 0.41 has no SDK call
for this). That costs the child ~1.1x the file in memory and ~10 s per 15 min of flight on 2
busy cores, and a copy of the file on disk meanwhile, once, after control has been handed back."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

# the SDK warns about write_footer=false on every run; the footer is written at the end instead
QUIET_FOOTER_WARNING = "re_log_encoding::rrd::file_sink=error"


def quiet_footer_warning() -> None:
    """Before rerun is first imported: keep Rerun's other warnings, drop the footer one."""
    current = os.environ.get("RUST_LOG")
    os.environ["RUST_LOG"] = f"{current},{QUIET_FOOTER_WARNING}" if current else f"warn,{QUIET_FOOTER_WARNING}"


def add_footer(rrd_path: str | Path, rerun_exe: str, timeout_s: float = 1800.0) -> str | None:
    """Rewrite ``rrd_path`` with a footer; None when done, else why not (the footer-less file is
    then left as it was: every reader still takes it by scanning).

    ``rerun rrd migrate X.rrd`` renames X.rrd to X.backup.rrd and writes X.rrd afresh; done in
    place, a kill during it left a partial run.rrd beside a run.backup.rrd, and a backup left so
    made the next run's migrate skip its file and still exit 0. So it runs on a copy in a private
    directory next to the file (same file system: the result replaces run.rrd atomically): run.rrd
    is whole at every moment, and nothing but run.rrd is left in --out."""
    path = Path(rrd_path)
    for stale in path.parent.glob(f".{path.name}.footer-*"):  # a rewrite killed before it ended
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
    try:
        work = Path(tempfile.mkdtemp(prefix=f".{path.name}.footer-", dir=path.parent))
    except OSError as exc:
        return f"no room for the rewrite beside {path.name}: {exc.strerror or exc}"
    try:
        copy = work / path.name
        shutil.copyfile(path, copy)
        r = subprocess.run([rerun_exe, "rrd", "migrate", str(copy)], capture_output=True, text=True,
                           timeout=timeout_s, stdin=subprocess.DEVNULL)
        if r.returncode != 0:
            return f"rerun rrd migrate exited {r.returncode}: {r.stderr.strip()[-300:]}"
        if not (work / f"{path.stem}.backup.rrd").is_file():  # migrate skipped the file: it says so, exits 0
            return f"rerun rrd migrate did not rewrite it: {(r.stderr + r.stdout).strip()[-300:]}"
        os.replace(copy, path)
        return None
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"rerun rrd migrate: {exc}"
    finally:
        shutil.rmtree(work, ignore_errors=True)
