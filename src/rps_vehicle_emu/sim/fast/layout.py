"""Where each number sits in the fast engine's parameter vector and output rows.

Plain integers so numba folds them as constants.
"""

# plant: the nonlinear model's constants (make_dynamics binds the same ones)
M_KG = 0
S_M2 = 1
CBAR_M = 2
IYY = 3
G = 4
MG = 5
RHO0 = 6
H0 = 7
HS = 8
T0K = 9
LAPSE = 10
GR = 11
K_NY = 12
K_ALPHA = 13
K_Q = 14
DE_LIM = 15
DVA = 16
DVW = 17
DAA = 18
DAW = 19
DGA = 20
DGW = 21
DQA = 22
DQW = 23
DNA = 24
DNW = 25
USE_D = 26
HOLD = 27
KP = 28
KI = 29
TAU_E = 30
FMAX = 31
V_REF = 32
F_TRIM = 33
SIN_G_TRIM = 34
CL0 = 35
CL_A = 36
CL_DE = 37
CL_MA = 38
CL_A2 = 39
CL_ADE = 40
CL_MAA = 41
CL_MADE = 42
CD0 = 43
CD_A = 44
CD_DE = 45
CD_MA = 46
CD_MAA = 47
CD_MADE = 48
CD_MA2 = 49
CM0 = 50
CM_A = 51
CM_DE = 52
CM_A2 = 53
CM_ADE = 54
CM_MAA = 55
CM_MADE = 56
X0 = 57
X1 = 58
X2 = 59
X3 = 60
X4 = 61
X5 = 62
X6 = 63
X7 = 64
N_YC0 = 65
PLANT_KIND = 66
FO_T = 67
FO_V = 68
FO_H0 = 69
FO_AMP = 70
FO_W = 71

# loop: rates, limits, envelope
DT = 72
N_STEPS = 73
SPT = 74
SPTM = 75
VEH_LO = 76
VEH_HI = 77
V_MIN = 78
V_MAX = 79
ENV_GAMMA = 80
ENV_ALPHA = 81
ENV_NY = 82
EPS = 83

# station: predictor, model, prefilter, preview, profile
CTRL_DT = 84
CTRL_KIND = 85
PRED_KIND = 86
PREVIEW = 87
UPLINK_S = 88
DOWNLINK_S = 89
VEH_DELAY = 90
PRED_HORIZON = 91
PRED_UPLINK = 92
PHI00 = 93
PHI01 = 94
PHI10 = 95
PHI11 = 96
PGAM0 = 97
PGAM1 = 98
A00 = 99
A01 = 100
A10 = 101
A11 = 102
B0 = 103
B1 = 104
PF_A10 = 105
PF_A11 = 106
PF_B1 = 107
PF_PHI00 = 108
PF_PHI01 = 109
PF_PHI10 = 110
PF_PHI11 = 111
PF_GAM0 = 112
PF_GAM1 = 113
PV_PHI00 = 114
PV_PHI01 = 115
PV_PHI10 = 116
PV_PHI11 = 117
PV_GAM0 = 118
PV_GAM1 = 119
PROF_KIND = 120
PROF_AMP = 121
PROF_START = 122
PROF_WIDTH = 123
PROF_F0 = 124
PROF_F1 = 125
PROF_DUR = 126
HIST_KEEP = 127
RUN_KEY = 128
STEP_QUANTUM = 129

# controllers
U_LO = 130
U_HI = 131
DIRECT_GAIN = 132
MODEL_V = 133
SP_GAMMA = 134
SP_C = 135
SP_ETA = 136
SP_EPS = 137
SP_KS = 138
SP_LMIN = 139
SP_LMAX = 140
SP_LINIT = 141
SP_SURFACE = 142
SP_VG = 143
SP_A11 = 144
SP_A12 = 145
LQR_K1 = 146
LQR_K2 = 147
LQR_K3 = 148
LQR_VG = 149
DS_C = 150
DS_KI = 151
DS_KAPPA = 152
DS_ETA = 153
DS_VG = 154
DS_T = 155

N_PARAMS = 156

# codes
PLANT_NONLINEAR, PLANT_FIRST_ORDER = 0, 1
CTRL_SPASM, CTRL_LQR, CTRL_DSMC, CTRL_DIRECT = 0, 1, 2, 3
PRED_PAPER, PRED_HISTORY, PRED_NONE = 0, 1, 2
PROFILE_CODES = {"hold": 0, "step": 1, "doublet": 2, "sweep": 3}
STOP_NONE, STOP_NAN, STOP_ENVELOPE = 0, 1, 2
STOP_NAMES = (None, "nan", "envelope")

# output rows: the StationTick fields and the VehicleSample fields, in their order
TICK_FIELDS = ('t_s',
               'theta_ref_rad',
               'theta_c_rad',
               'theta_c_dot_radps',
               'raw_command_rad',
               'theta_delayed_rad',
               'n_y_delayed_g',
               'telemetry_age_s',
               'theta_pred_rad',
               'n_y_pred_g',
               'horizon_s',
               's',
               'lambda_hat',
               'u_unlimited_g',
               'u_g',
               'non_finite')
TRUTH_FIELDS = ('t_s',
                'V_mps',
                'alpha_rad',
                'gamma_rad',
                'q_radps',
                'H_m',
                'pitch_rad',
                'n_y_g',
                'elevator_rad',
                'thrust_n',
                'n_yc_g',
                'mach')
T_T_S = 0
T_THETA_REF_RAD = 1
T_THETA_C_RAD = 2
T_THETA_C_DOT_RADPS = 3
T_RAW_COMMAND_RAD = 4
T_THETA_DELAYED_RAD = 5
T_N_Y_DELAYED_G = 6
T_TELEMETRY_AGE_S = 7
T_THETA_PRED_RAD = 8
T_N_Y_PRED_G = 9
T_HORIZON_S = 10
T_S = 11
T_LAMBDA_HAT = 12
T_U_UNLIMITED_G = 13
T_U_G = 14
T_NON_FINITE = 15
S_T_S = 0
S_V_MPS = 1
S_ALPHA_RAD = 2
S_GAMMA_RAD = 3
S_Q_RADPS = 4
S_H_M = 5
S_PITCH_RAD = 6
S_N_Y_G = 7
S_ELEVATOR_RAD = 8
S_THRUST_N = 9
S_N_YC_G = 10
S_MACH = 11
