"""Our derived model beside JSBSim's F-16: the CAS's load response, the bare airframe's short
period, and Cases I–III with every controller/predictor pair on both plants.

    .venv/bin/python bench/jsbsim_fidelity.py [--quick] [--json out/fidelity.json] > out/jsbsim_fidelity.md

Prints the markdown that docs/results.md ("A second plant: JSBSim's F-16") quotes. --quick: only
the history predictor in the case matrix.
"""

from __future__ import annotations

import argparse
import json
import typing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from rps_gcs.config.schema import PredictorConfig
from rps_vehicle_emu.config import load_airframe
from rps_sim.config import load_sim_config
from rps_sim.lockstep import run
from rps_sim.metrics import compute
from rps_vehicle_emu.vehicle.identify import cas_step_fit, step_fit
from rps_vehicle_emu.vehicle.jsbsim_model import load_fdm
from rps_vehicle_emu.vehicle.jsbsim_vehicle import JsbsimVehicle, trim_jsbsim
from rps_vehicle_emu.vehicle.model import ResolvedUncertainty, make_dynamics
from rps_vehicle_emu.vehicle.params import CasGains, SpeedHold
from rps_vehicle_emu.vehicle.trim import trim

ROOT = Path(__file__).resolve().parents[1]
CASES = ["case1", "case2", "case3_short", "case3_long"]
PLANTS = [("derived", "{case}.toml"), ("JSBSim F-16", "jsbsim_f16_{case}.toml")]
CASE2_DELTAS = ResolvedUncertainty(True, ((0.0, 0.0),) * 5, 0.10, -0.10, 0.30)  # Case II Delta_i, no d_i
FROZEN_CAS = CasGains(k_ny=0.0, k_alpha=1.0, k_q=-1e-9)  # elevator held at trim: the bare airframe
DAMPED = ["vehicle.jsbsim.cas.k_q=-0.7476"]  # the paper's k_q doubled: more pitch-rate damping
VARIANTS = [(c, "JSBSim F-16, k_q doubled", "jsbsim_f16_{case}.toml", label, sets + DAMPED)
            for c in ("case1", "case2")
            for label, sets in (("SPASM ε=0.1 (paper) + history", ["controller.kind=spasm", "predictor.kind=history"]),
                                ("SPASM ε=1.0 + history", ["controller.kind=spasm", "predictor.kind=history",
                                                           "controller.spasm.epsilon=1.0"]))]


def pairs(quick: bool) -> list[tuple[str, list[str]]]:
    kinds = ["history"] if quick else list(typing.get_args(PredictorConfig.model_fields["kind"].annotation))
    out = []
    for label, sets in (("SPASM ε=0.1 (paper)", ["controller.kind=spasm"]),
                        ("SPASM ε=1.0", ["controller.kind=spasm", "controller.spasm.epsilon=1.0"]),
                        ("LQR", ["controller.kind=lqr"])):
        out += [(f"{label} + {k}", sets + [f"predictor.kind={k}"]) for k in kinds]
    return out


def one(job):
    case, plant, pattern, label, sets = job
    try:
        m = compute(run(load_sim_config(ROOT / "configs" / pattern.format(case=case), sets)))
    except Exception as e:  # a predictor another branch added may need keys these files lack
        m = {"error": f"{type(e).__name__}: {e}"}
    return case, plant, label, m


def short_period(eigs: np.ndarray) -> str:
    """The fastest pair (or real roots) of the longitudinal modes, as text."""
    fast = sorted(eigs, key=lambda z: -abs(z))[:2]
    if abs(fast[0].imag) > 1e-6:
        wn = abs(fast[0])
        return f"ω_n {wn:.2f} rad/s, ζ {-fast[0].real / wn:.2f}"
    return "real roots " + ", ".join(f"{z.real:.2f}" for z in sorted(fast, key=lambda z: z.real)) + " 1/s"


def derived_longitudinal_eigs() -> np.ndarray:
    """Central-difference Jacobian of eqs. (1)-(3) in (V, alpha, gamma, q) at trim, elevator and thrust held."""
    af = load_airframe(ROOT / "configs" / "vehicle.toml")
    p = af.params.model_copy(update={"cas": FROZEN_CAS, "speed_hold": SpeedHold(enabled=False)})
    unc = ResolvedUncertainty.none()
    tr = trim(p, unc, af.initial.V_mps, af.initial.H_m)
    f = make_dynamics(p, unc, tr.speed_ref)
    x0, A = list(tr.x0), np.zeros((4, 4))
    for j in range(4):
        h = 1e-6 * max(1.0, abs(x0[j]))
        xp, xm = list(x0), list(x0)
        xp[j] += h
        xm[j] -= h
        A[:, j] = (np.array(f(0.0, xp, 1.0)[:4]) - np.array(f(0.0, xm, 1.0)[:4])) / (2 * h)
    return np.linalg.eigvals(A)


def jsbsim_longitudinal_eigs() -> np.ndarray:
    """JSBSim's own FGLinearization at the trim, the (Vt, alpha, theta, q) block."""
    import jsbsim

    cfg = load_sim_config(ROOT / "configs" / "jsbsim_f16_case1.toml").file.vehicle.jsbsim
    v = JsbsimVehicle(cfg.model_copy(update={"cas": FROZEN_CAS}), ResolvedUncertainty.none(), 1000)
    A = np.array(jsbsim.FGLinearization(v.fdm).system_matrix)
    return np.linalg.eigvals(A[:4, :4])


def load_response_rows() -> list[str]:
    af = load_airframe(ROOT / "configs" / "vehicle.toml")
    cfg = load_sim_config(ROOT / "configs" / "jsbsim_f16_case1.toml").file.vehicle.jsbsim
    rows = []
    for label, unc in (("nominal", ResolvedUncertainty.none()), ("Case II Δ_i", CASE2_DELTAS)):
        ours = cas_step_fit(af.params, unc, af.initial.V_mps, af.initial.H_m, step_g=0.5)
        jsb = step_fit(JsbsimVehicle(cfg, unc, 1000), step_g=0.5, duration_s=3.0)
        damped = step_fit(JsbsimVehicle(cfg.model_copy(update={"cas": cfg.cas.model_copy(update={"k_q": -0.7476})}),
                                        unc, 1000), step_g=0.5, duration_s=3.0)
        for plant, f in (("derived", ours), ("JSBSim F-16", jsb), ("JSBSim F-16, k_q doubled", damped)):
            rows.append(f"| {plant} | {label} | {f.T_s:.3f} | {f.gain:.3f} | {100 * f.rms_residual_g / f.step_g:.1f} "
                        f"| {f.t63_s:.3f} | {100 * f.overshoot_g / f.step_g:.1f} |")
    return rows


def own_fcs_rows() -> list[str]:
    """The F-16's own pitch FCS (fbw-override off, trimmed with it in the loop): 2 s hands off,
    then a -0.05 stick step (fcs/elevator-cmd-norm): what it makes of a pilot's input."""
    cfg = load_sim_config(ROOT / "configs" / "jsbsim_f16_case1.toml").file.vehicle.jsbsim
    fdm = load_fdm(cfg.aircraft, 1.0 / cfg.fdm_rate_hz)
    tr = trim_jsbsim(fdm, cfg, ResolvedUncertainty.none(), own_fcs=True)

    def n_y() -> float:
        a = fdm["aero/alpha-rad"]
        return (fdm["forces/fbx-total-lbs"] * np.sin(a) - fdm["forces/fbz-total-lbs"] * np.cos(a)) / (
            fdm["inertia/mass-slugs"] * fdm["accelerations/gravity-ft_sec2"])

    frames = 0
    for _ in range(2 * cfg.fdm_rate_hz):
        fdm.run()
    n0 = n_y()
    rows = [f"| hands off, 2 s after trim | n_y {n0:.4f} g (trim {tr.n_y_g:.4f} g), "
            f"γ {fdm['flight-path/gamma-rad']:.5f} rad |"]
    fdm["fcs/elevator-cmd-norm"] = -0.05
    for t_s in (0.5, 1.0, 2.0, 4.0, 8.0):
        while frames < t_s * cfg.fdm_rate_hz:
            fdm.run()
            frames += 1
        rows.append(f"| stick -0.05, after {t_s:g} s | Δn_y {n_y() - n0:+.3f} g, q {fdm['velocities/q-rad_sec']:.4f} "
                    f"rad/s, V {fdm['velocities/vt-fps'] * 0.3048:.1f} m/s |")
    return rows


def fmt(m: dict) -> str:
    if "error" in m:
        return f"error: {m['error'][:60]} | | | | | |"
    lam = "–" if m["lambda_hat_final"] is None else f"{m['lambda_hat_final']:.3f}"
    return (f"{m['status']} | {m['iae_theta_rad_s']:.3f} | {m['final_abs_error_rad']:.4f} | "
            f"{m['n_yc_peak_to_peak_last_5s_g']:.3f} | {m['n_yc_max_abs_g']:.2f} | {lam}")


def print_variants(results: list) -> None:
    print("\n### Case I and II on the F-16 with the paper's k_q doubled (`--set vehicle.jsbsim.cas.k_q=-0.7476`)\n")
    print("| case | controller + predictor | status | IAE | final err | n_yc p-p | max n_yc | λ̂ |")
    print("|---|---|---|---|---|---|---|---|")
    for case, _, label, m in results:
        print(f"| {case} | {label} | {fmt(m)} |")


def print_tables(results: list, quick: bool) -> None:
    print("### The load response n_y/n_yc (CAS with the paper's gains, 0.5 g step, 3 s; fit K/(T s + 1))\n")
    print("| plant | coefficients | fitted T [s] | gain | rms residual [%] | t₆₃ [s] | overshoot [%] |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(load_response_rows()))
    print("\n### The F-16's own pitch FCS (fcs/fbw-override = 0), from the same trim\n")
    print("| input | response |\n|---|---|")
    print("\n".join(own_fcs_rows()))
    print("\n### The bare airframe's short period (elevator and thrust held at trim, 8000 m, 246 m/s)\n")
    print("| plant | short period | all longitudinal eigenvalues [1/s] |\n|---|---|---|")
    for plant, eigs in (("derived", derived_longitudinal_eigs()), ("JSBSim F-16", jsbsim_longitudinal_eigs())):
        listed = ", ".join(f"{z.real:.3f}{z.imag:+.3f}j" if abs(z.imag) > 1e-9 else f"{z.real:.3f}"
                           for z in sorted(eigs, key=lambda z: (z.real, z.imag)))
        print(f"| {plant} | {short_period(eigs)} | {listed} |")
    print("\n### Cases I–III on both plants (200 Hz station; status, IAE [rad·s], final abs err [rad], "
          "n_yc p-p last 5 s [g], max n_yc [g], λ̂ final)\n")
    print("| case | controller + predictor | derived: status | IAE | final err | n_yc p-p | max n_yc | λ̂ "
          "| JSBSim F-16: status | IAE | final err | n_yc p-p | max n_yc | λ̂ |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    by = {(c, p, label): m for c, p, label, m in results}
    for case in CASES:
        for label, _ in pairs(quick):
            print(f"| {case} | {label} | {fmt(by[(case, 'derived', label)])} | "
                  f"{fmt(by[(case, 'JSBSim F-16', label)])} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="only the history predictor in the case matrix")
    ap.add_argument("--json", help="also write every metrics dict to this file")
    a = ap.parse_args()
    jobs = [(c, plant, pattern, label, sets) for c in CASES for plant, pattern in PLANTS
            for label, sets in pairs(a.quick)]
    with ProcessPoolExecutor(2) as ex:
        results = list(ex.map(one, jobs + VARIANTS))
    print_tables(results[:len(jobs)], a.quick)
    print_variants(results[len(jobs):])
    if a.json:
        Path(a.json).write_text(json.dumps([{"case": c, "plant": p, "pair": lb, **m} for c, p, lb, m in results],
                                           indent=1))


if __name__ == "__main__":
    main()
