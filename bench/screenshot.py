"""Render a recording in the Rerun viewer, headless, into a PNG (make screenshot).

    .venv/bin/python bench/screenshot.py out/demo/run.rrd docs/img/quickened_display.png

Needs Mesa's software Vulkan rasteriser (Debian: mesa-vulkan-drivers); without it wgpu falls
back to GL and the headless viewer cannot render.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

LVP = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"


def main() -> int:
    src, dst = Path(sys.argv[1]).resolve(), Path(sys.argv[2])
    if not src.exists():
        print(f"screenshot: {src} does not exist (run make demo first)", file=sys.stderr)
        return 2
    if Path(LVP).exists():
        os.environ.setdefault("VK_ICD_FILENAMES", LVP)
    else:
        print("screenshot: Mesa's lavapipe is missing: apt-get install mesa-vulkan-drivers", file=sys.stderr)
        return 2
    os.environ.setdefault("RERUN_ANALYTICS", "0")
    from rerun.experimental import ViewerClient

    bin_dir = Path(sys.executable).parent
    viewer = ViewerClient.spawn(headless=True, port=9877, hide_welcome_screen=True,
                                executable_path=str(bin_dir / "rerun"))
    try:
        viewer.open(str(src))
        time.sleep(4.0)  # let the software renderer load and lay out the recording
        # the cursor where the 20 s window shows the manoeuvre: pilot step at 1 s after engaging
        viewer.set_time("gcs_time", duration=float(os.environ.get("RPS_SCREENSHOT_T", "16")), play_state="paused")
        time.sleep(2.0)
        dst.parent.mkdir(parents=True, exist_ok=True)
        viewer.save_screenshot(str(dst))
    finally:
        viewer.quit()
    print(f"wrote {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
