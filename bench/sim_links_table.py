"""Case II over realistic links (docs/results.md, "Case II over netem links"): SPASM and DSMC,
known vs measured horizon, at a few jitter / loss settings. Prints a markdown table.

    .venv/bin/python bench/sim_links_table.py
"""

from __future__ import annotations

from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.metrics import compute

LINKS = [
    ("fixed 0.25 s each way", []),
    ("delay 250ms 20ms", ["link.uplink_netem=delay 250ms 20ms", "link.downlink_netem=delay 250ms 20ms"]),
    ("delay 250ms 50ms", ["link.uplink_netem=delay 250ms 50ms", "link.downlink_netem=delay 250ms 50ms"]),
    ("delay 250ms 20ms loss 5%", ["link.uplink_netem=delay 250ms 20ms loss 5%",
                                  "link.downlink_netem=delay 250ms 20ms loss 5%"]),
    ("delay 250ms 20ms loss 20%", ["link.uplink_netem=delay 250ms 20ms loss 20%",
                                   "link.downlink_netem=delay 250ms 20ms loss 20%"]),
    ("down: delay 250ms reorder 10%", ["link.downlink_netem=delay 250ms reorder 10%"]),
]


def row(name: str, sets: list[str], kind: str, horizon: str) -> str:
    m = compute(run(load_sim_config("configs/case2.toml", sets + [f"controller.kind={kind}",
                                                                   f"predictor.horizon={horizon}"])))
    meas = m["link"].get("measured")
    est = f"{meas['uplink_s']:.3f} / {meas['downlink_s']:.3f} / {meas['rtt_s']:.3f}" if meas else "–"
    lost = m["link"]["uplink"]["lost"] + m["link"]["downlink"]["lost"]
    return (f"| {name} | {kind} | {horizon} | {m['status']} | {m['iae_theta_rad_s']:.4f} | "
            f"{m['final_abs_error_rad']:.4f} | {m['n_yc_peak_to_peak_last_5s_g']:.3f} | {lost} | {est} |")


def main() -> None:
    print("| link (both ways unless stated) | controller | horizon | status | IAE [rad·s] | final abs err [rad] "
          "| n_yc p-p last 5 s [g] | packets lost (up + down) | measured up / down / RTT [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, sets in LINKS:
        for kind in ("spasm", "dsmc"):
            for horizon in ("known", "measured"):
                print(row(name, sets, kind, horizon), flush=True)


if __name__ == "__main__":
    main()
