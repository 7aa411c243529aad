"""The README shows what the station prints and draws: its sample status line is the line the
console writes for those values, and the link badge's thresholds it gives are the code's."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

from rps_gcs.display import hud_geometry as hg
from rps_gcs.session.link import LOSS_MIN_EXPECTED, LOSS_WINDOW_S
from rps_gcs.shell.console import Console
from rps_gcs.status import Status

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()


def _readme_status_lines() -> list[str]:
    return re.findall(r"^status: .*$", README, flags=re.M)


def test_the_readme_status_line_is_what_the_console_prints_on_a_terminal_and_in_a_log():
    st = Status(t_s=10.2, heard=True, phase="FLYING", mode="REMOTE", rtt_s=0.50, loss=0.02,
                gamma_rad=math.radians(16.03), gamma_ref_rad=math.radians(18.18), n_yc_g=1.45, lambda_hat=0.011,
                failsafe=False, sample_age_s=0.28)
    printed = []
    for tty in (False, True):  # a log file, and a terminal that stderr shares
        buf = io.StringIO()
        buf.isatty = lambda tty=tty: tty  # type: ignore[method-assign]
        c = Console(buf, stderr_tty=True)
        c.status(st)
        c.close()
        printed.append(buf.getvalue().rstrip("\n"))
    assert printed[0] == printed[1]
    assert _readme_status_lines() == [printed[0]]


def test_the_readme_gives_the_link_badge_thresholds_the_code_uses():
    text = " ".join(README[README.index("The link badge reads"):][:1600].split())
    for fraction in (hg.LOSS_AMBER, hg.LOSS_RED):
        assert f"{100 * fraction:.0f} %" in text
    for fraction in (hg.SILENCE_AMBER, hg.LATE_AMBER):
        assert f"{fraction:g} of the failsafe timeout" in text
    assert LOSS_WINDOW_S == 1.0 and "over the last second" in text
    assert (f"expects {LOSS_MIN_EXPECTED} samples" in text
            and f"under {LOSS_MIN_EXPECTED / LOSS_WINDOW_S:.0f} Hz" in text)
