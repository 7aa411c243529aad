"""Render a recording in the Rerun viewer, headless, into a PNG (make screenshot).

    .venv/bin/python -m tools.screenshot out/demo/run.rrd docs/img/quickened_display.png [--crops]

With ``--crops`` (the layout "both": HUD top left, 3D view under it) it also writes the HUD and
the 3D view alone beside the PNG (``hud.png``, ``world_3d.png``) and fails if the HUD region
is blank (fewer than 1 % of its pixels differ from the background).

Needs Mesa's software Vulkan rasteriser (Debian: mesa-vulkan-drivers); without it wgpu falls
back to GL and the headless viewer cannot render.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

LVP = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json"


# regions of the "both" layout as fractions of the window (left, top, right, bottom)
CROPS = {"hud.png": (0.0, 0.045, 0.6, 0.595), "world_3d.png": (0.0, 0.61, 0.6, 0.965)}


def largest_lead_s(rrd: Path) -> float:
    """The station time where the predicted gamma leads the delayed one most."""
    import numpy as np

    from rps_gcs.display.rerun_display import read_series

    t, pred = read_series(rrd, "/fpa/predicted")
    td, delayed = read_series(rrd, "/fpa/delayed")
    if not len(t) or not len(td):
        return 16.0
    return float(t[int(np.argmax(np.abs(pred - np.interp(t, td, delayed))))])


def crops(dst: Path) -> int:
    import numpy as np
    from PIL import Image

    img = Image.open(dst).convert("RGB")
    w, h = img.size
    for name, (left, top, right, bottom) in CROPS.items():
        part = img.crop((int(left * w), int(top * h), int(right * w), int(bottom * h)))
        part.save(dst.parent / name)
        a = np.asarray(part, dtype=int)
        background = np.median(a.reshape(-1, 3), axis=0)
        drawn = float(np.mean(np.abs(a - background).sum(axis=2) > 60))
        print(f"{dst.parent / name}: {100 * drawn:.1f} % of the pixels drawn")
        if name == "hud.png" and drawn < 0.01:
            print("screenshot: the HUD region is blank", file=sys.stderr)
            return 1
    return 0


def main() -> int:
    args = [a for a in sys.argv[1:] if a != "--crops"]
    src, dst = Path(args[0]).resolve(), Path(args[1])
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
        # the cursor where quickening shows most (RPS_SCREENSHOT_T overrides)
        t_shot = float(os.environ.get("RPS_SCREENSHOT_T", "nan"))
        viewer.set_time("gcs_time", duration=t_shot if t_shot == t_shot else largest_lead_s(src), play_state="paused")
        time.sleep(2.0)
        dst.parent.mkdir(parents=True, exist_ok=True)
        viewer.save_screenshot(str(dst))
    finally:
        viewer.quit()
    print(f"wrote {dst}")
    return crops(dst) if "--crops" in sys.argv else 0


if __name__ == "__main__":
    sys.exit(main())
