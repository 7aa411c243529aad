"""The signing replay table kept across restarts (rps-emu --signing-state): loaded at start,
saved every second and at exit, through rps_gcs.mavlink.signing's atomic writer."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable

from rps_gcs.mavlink import signing


class SigningStateFile:
    """``path`` None: not kept. ``core``: the MavlinkVehicle whose table it is; ``log``: the
    process's JSON-line logger."""

    def __init__(self, path: str | Path | None, core: Any, log: Callable[[str], None]):
        self.path = Path(path) if path is not None else None
        self.core = core
        self.log = log
        self._save_failed = False

    def load(self) -> None:
        """Restore the replay table a previous run saved: a signed frame it accepted (or an
        older one) is a replay now too, not a new stream within signing's 60 s window."""
        if self.path is None or self.core.signing_key is None:
            return
        try:
            streams = signing.load_streams(self.path)
        except ValueError as exc:
            self.log(json.dumps({"event": "signing_state", "error": str(exc)}))
            return
        self.core.restore_signing_streams(streams)
        self.log(json.dumps({"event": "signing_state", "loaded": str(self.path), "streams": len(streams)}))

    def save(self) -> None:
        if self.path is None or self.core.signing_key is None or not self.core.signing_streams:
            return
        try:
            signing.save_streams(self.path, self.core.signing_streams)
        except OSError as exc:
            if not self._save_failed:  # said once; the vehicle keeps flying
                self._save_failed = True
                self.log(json.dumps({"event": "signing_state", "error": f"{self.path}: {exc}"}))
