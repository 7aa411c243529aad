"""Where each number sits in the fast engine's parameter vector ``P``, its station state ``S`` and
its output rows, generated from names: a scalar slot per name in the strings below, and for each
station law a block of its gains NamedTuple's fields (rps_sim.fast.laws loads and stores them by
the same layout). A field added to a law's gains gets its slot here without an edit.

The slots are plain module integers, so numba folds them as constants.
"""

from __future__ import annotations

import typing

from rps_gcs.control.direct import DirectGains
from rps_gcs.control.dsmc import DsmcGains, DsmcState
from rps_gcs.control.lqr import LqrGains, LqrState
from rps_gcs.control.spasm import SpasmGains, SpasmState
from rps_gcs.pilot.model import PilotGains, PilotState
from rps_gcs.pilot.reference import PrefilterGains, ProfileGains
from rps_gcs.prediction.linear_model import StepGains
from rps_gcs.prediction.smith import SmithGains, SmithState


def flat_size(nt: type) -> int:
    """How many floats a (possibly nested) NamedTuple of floats holds."""
    hints = typing.get_type_hints(nt)
    return sum(flat_size(hints[f]) if is_namedtuple(hints[f]) else 1 for f in nt._fields)


def is_namedtuple(t) -> bool:
    return isinstance(t, type) and issubclass(t, tuple) and hasattr(t, "_fields")


class Slots:
    """Consecutive indices: one per name, or a block per NamedTuple."""

    def __init__(self) -> None:
        self.n = 0
        self.blocks: dict[str, tuple[int, type]] = {}

    def names(self, names: str) -> dict[str, int]:
        out = {}
        for name in names.split():
            out[name] = self.n
            self.n += 1
        return out

    def block(self, name: str, nt: type) -> int:
        start = self.n
        self.blocks[name] = (start, nt)
        self.n += flat_size(nt)
        return start


PARAMS = Slots()
# plant: the nonlinear model's constants (make_dynamics binds the same ones)
globals().update(PARAMS.names("""
    M_KG S_M2 CBAR_M IYY G MG RHO0 H0 HS T0K LAPSE GR K_NY K_ALPHA K_Q DE_LIM
    DVA DVW DAA DAW DGA DGW DQA DQW DNA DNW USE_D HOLD KP KI TAU_E FMAX V_REF F_TRIM SIN_G_TRIM
    CL0 CL_A CL_DE CL_MA CL_A2 CL_ADE CL_MAA CL_MADE CD0 CD_A CD_DE CD_MA CD_MAA CD_MADE CD_MA2
    CM0 CM_A CM_DE CM_A2 CM_ADE CM_MAA CM_MADE X0 X1 X2 X3 X4 X5 X6 X7 N_YC0 PLANT_KIND
    FO_T FO_V FO_H0 FO_AMP FO_W
"""))
# loop: rates, limits, envelope
globals().update(PARAMS.names("DT N_STEPS SPT SPTM VEH_LO VEH_HI V_MIN V_MAX ENV_GAMMA ENV_ALPHA ENV_NY EPS"))
# station: rates and delays, the model, the history predictor's keys, the controller's kind and limits
globals().update(PARAMS.names("""
    CTRL_DT CTRL_KIND PRED_KIND PREVIEW UPLINK_S DOWNLINK_S VEH_DELAY PRED_HORIZON PRED_UPLINK MEASURED MAX_HORIZON
    A00 A01 A10 A11 B0 B1 HIST_KEEP RUN_KEY STEP_QUANTUM U_LO U_HI AIMS_KEEP SM_KEEP PILOT_KIND
"""))
# the station's laws: each block holds its gains NamedTuple's fields in order
PAPER = PARAMS.block("paper", StepGains)  # predictor.paper_step (paper_implicit: ImplicitPredictor.step)
PREFILTER = PARAMS.block("prefilter", PrefilterGains)
PREVIEW_STEP = PARAMS.block("preview", StepGains)  # Prefilter.preview_gains at the known horizon
PROFILE = PARAMS.block("profile", ProfileGains)
SPASM = PARAMS.block("spasm", SpasmGains)
SPASM_INIT = PARAMS.block("spasm_init", SpasmState)  # SpasmState.initial
LQR = PARAMS.block("lqr", LqrGains)
DSMC = PARAMS.block("dsmc", DsmcGains)
DIRECT = PARAMS.block("direct", DirectGains)
SMITH = PARAMS.block("smith", SmithGains)  # smith.smith_step (smith and filtered_smith)
SMITH_INIT = PARAMS.block("smith_init", SmithState)  # SmithState.initial
PILOT = PARAMS.block("pilot", PilotGains)  # pilot.model.crossover_step (pilot.source "model")
PILOT_INIT = PARAMS.block("pilot_init", PilotState)  # PilotState.initial
PILOT_TARGET = PARAMS.block("pilot_target", StepGains)  # the pilot's task: its own prefilter's step
N_PARAMS = PARAMS.n

STATE = Slots()
# the station's state vector S: the prefilter, the last finite raw command, the latest telemetry,
# the command history's extent, the aims' extent (control.aims.Aims), the Smith model's stored states'
# extent, the pilot model's task (its prefilter), then each law's state
globals().update(STATE.names("ST_PF0 ST_PF1 ST_LAST_RAW ST_HAS_LATEST ST_LT_MEAS ST_LT_ARR ST_LTHETA ST_LNY "
                             "ST_HBASE ST_HN ST_AIM_HEAD ST_AIM_N ST_SM_HEAD ST_SM_N ST_PT0 ST_PT1"))
ST_SPASM = STATE.block("spasm", SpasmState)
ST_LQR = STATE.block("lqr", LqrState)
ST_DSMC = STATE.block("dsmc", DsmcState)
ST_SMITH = STATE.block("smith", SmithState)
ST_PILOT = STATE.block("pilot", PilotState)
N_STATE = STATE.n

LINK = Slots()
# a measured-horizon run's link row per control tick (fast.measured): the measured link trusted
# (1.0) or not, the uplink predicted across (vehicle dead time included), the preview's step for it
globals().update(LINK.names("LINK_USE LINK_UP"))
LINK_PREVIEW = LINK.block("preview", StepGains)
LINK_ROW = LINK.n


# codes
PLANT_NONLINEAR, PLANT_FIRST_ORDER = 0, 1
CTRL_SPASM, CTRL_LQR, CTRL_DSMC, CTRL_DIRECT = 0, 1, 2, 3
PRED_PAPER, PRED_HISTORY, PRED_NONE, PRED_SMITH, PRED_IMPLICIT = 0, 1, 2, 3, 4
PILOT_NONE, PILOT_GAMMA, PILOT_NYC = 0, 1, 2  # the profile flies; a pilot model commands gamma; it flies n_yc
STOP_NONE, STOP_NAN, STOP_ENVELOPE = 0, 1, 2
STOP_NAMES = (None, "nan", "envelope")

# output rows: the StationTick fields and the VehicleSample fields, in their order; a tick row
# (ROW_FIELDS) also holds the pilot model's target (SimResult.pilot_target_rad, NaN without one)
TICK_FIELDS = ("t_s", "theta_ref_rad", "theta_c_rad", "theta_c_dot_radps", "raw_command_rad", "theta_delayed_rad",
               "n_y_delayed_g", "telemetry_age_s", "theta_pred_rad", "n_y_pred_g", "horizon_s", "s", "lambda_hat",
               "u_unlimited_g", "u_g", "non_finite", "sample_age_s", "stale")
TRUTH_FIELDS = ("t_s", "V_mps", "alpha_rad", "gamma_rad", "q_radps", "H_m", "pitch_rad", "n_y_g", "elevator_rad",
                "thrust_n", "n_yc_g", "mach")
ROW_FIELDS = TICK_FIELDS + ("pilot_target_rad",)
globals().update({"T_" + f.upper(): i for i, f in enumerate(ROW_FIELDS)})
globals().update({"S_" + f.upper(): i for i, f in enumerate(TRUTH_FIELDS)})
