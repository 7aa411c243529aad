"""Our versions of the paper's Figs. 3-13, side by side with what each figure shows there.

    .venv/bin/python bench/paper_figures.py --out docs/img/paper
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rps_sim import figures as F
from rps_sim.config import load_sim_config
from rps_sim.lockstep import run

ROOT = Path(__file__).resolve().parents[1]


def sim(case: str, *sets: str):
    return run(load_sim_config(ROOT / "configs" / f"{case}.toml", list(sets)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "docs" / "img" / "paper"))
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    c1_lqr = sim("case1", "controller.kind=lqr")
    c1_spasm = sim("case1")
    c1_spasm_eps = sim("case1", "controller.spasm.epsilon=1.0")
    F.tracking([c1_lqr, c1_spasm, c1_spasm_eps], "Fig. 3 — Case I tracking (dash-dot: paper ε = 0.1; dotted: ε = 1.0)",
               out / "fig03_case1_tracking.png")
    c2_lqr = sim("case2", "controller.kind=lqr", "predictor.kind=none")
    F.tracking([c2_lqr], "Fig. 4 — Case II, LQR without predictor, 0.5 s delay", out / "fig04_case2_lqr.png")
    c2 = sim("case2")
    c2_paper = sim("case2", "predictor.kind=paper")
    F.tracking([c2, c2_paper], "Fig. 5 — Case II, SPASM: history predictor vs eq. (12) literally",
               out / "fig05_case2_spasm.png")
    F.prediction(c2, "Fig. 6 — Case II state prediction (history predictor)", out / "fig06_case2_prediction.png")
    F.series([c2, c2_paper], "s", "s [-]", "Fig. 7 — Case II sliding surface", out / "fig07_case2_s.png")
    F.series([c2, c2_paper], "u_g", "n_yc [g]", "Fig. 8 — Case II command n_yc (total g)", out / "fig08_case2_nyc.png",
             offset=1.0)
    F.series([c2, sim("case2", "controller.spasm.epsilon=1.0")], "lambda_hat", "λ̂ [s]",
             "Fig. 9 — Case II estimated CAS lag λ̂ (paper: → 0.25)", out / "fig09_case2_lambda.png")
    c3s, c3l = sim("case3_short"), sim("case3_long")
    F.prediction(c3s, "Fig. 10 — Case III, true delay 0.1 s, predictor 0.3 s", out / "fig10_case3_short_prediction.png")
    F.prediction(c3l, "Fig. 11 — Case III, true delay 0.5 s, predictor 0.3 s", out / "fig11_case3_long_prediction.png")
    F.series([c3s, c3l], "u_g", "n_yc [g]", "Fig. 12 — Case III command n_yc", out / "fig12_case3_nyc.png", offset=1.0)
    F.tracking([c3s, c3l], "Fig. 13 — Case III tracking", out / "fig13_case3_tracking.png")
    print(f"wrote {len(list(out.glob('fig*.png')))} figures to {out}")


if __name__ == "__main__":
    main()
