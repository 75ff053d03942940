"""Column layout of the per-configuration parameter table handed to the bearing kernels.

One row per configuration, one column per slot below, in the runtime's float type. Kernels take
the table as an ndarray argument, so they compile once and serve any batch size and any mix of
speeds, formulations and waviness conventions. ``bearing/_batch.py`` fills it.
"""

from .._params import Waviness

N_BALLS = 0  # number of balls N_b (stored as a float)
COS_B0 = 1  # cos of the nominal contact angle
SIN_B0 = 2
L_INNER = 3  # L_i0 = r_gi - r_b [m]
L_OUTER = 4  # L_o0 = r_go - r_b [m]
R_OUTER = 5  # R_o, radius of the outer groove-centre locus [m]
K_INNER = 6  # Hertz stiffness K_i [N/m^1.5]
K_OUTER = 7
FILM_INNER = 8  # film coefficient in deflection form: h = FILM * delta^-FILM_DELTA_EXPONENT [m^1.1005]
FILM_OUTER = 9
CENTRIFUGAL = 10  # F_c [N]
FRICTION_INNER = 11  # lambda_i M_g / d_b [N]
FRICTION_OUTER = 12  # lambda_o M_g / d_b [N]
TILT_MOMENT = 13  # lambda_o M_g r_go / d_b [N m]: Q_theta of a loaded outer contact (Eq. 22)
CAGE_SPEED = 14  # omega_c [rad/s]
SPIN_SPEED = 15  # omega_s [rad/s]
SPEED = 16  # Omega [rad/s]
TIME = 17  # time at which the load distribution reads the waviness and ball azimuths [s]
FORMULATION = 18  # 0 consistent, 1 paper (docs/model.md section 4)
WAVINESS_PHASE = 19  # 0 paper, 1 geometric (docs/model.md section 3)
FORCE_SCALE = 20  # load scale F_s [N] for the convergence tests
TOLERANCE = 21  # relative race residual tolerance (of F_s)
FILM_CAP_INNER = 22  # largest film thickness h_max [m], Hamrock-Dowson at the load of W = FILM_MIN_LOAD
FILM_CAP_OUTER = 23
BALL_TOLERANCE = 24  # relative ball residual tolerance (of F_s)
FILM_THIN_INNER = 25  # delta above which the film thins below h_max: (Hd / h_max)^(1/b) [m]
FILM_THIN_OUTER = 26
HARMONICS = 27  # 5 slots: number of harmonics on each surface (layout.SURFACES order)
LOAD = 32  # 5 slots: external load [F_u, F_v, F_w, M_u, M_v] on the outer race [N, N m]
TRACTION = 37  # traction coefficient mu [-]: a contact's friction is limited to mu Q (kernels/_contact.py)
GROOVE_OUTER = 38  # r_go [m], the arm of the outer contact's friction in Q_theta (Eq. 22)
BALL_OWN_HARMONICS = 39  # harmonics of each ball's own waviness (harmonic-table surface BALL_OWN + j); 0: none
SATURATION_INNER = 40  # Q [N] from which the inner friction is lambda_i M_g / d_b exactly (kernels/_contact.py)
SATURATION_OUTER = 41
N_SLOTS = 42

#: mu Q / m from which tanh(mu Q / m) rounds to 1 in double precision (1 - tanh 20 = 8.5e-18, below half
#: an ulp): a contact's friction is then m = lambda M_g / d_b exactly (kernels/_contact.py, limited_friction).
FRICTION_SATURATION = 20.0

FORMULATION_CODES = {"consistent": 0, "paper": 1}
WAVINESS_PHASE_CODES = {"paper": 0, "geometric": 1}

# Waviness surfaces, the second axis of the harmonic table [config, surface, harmonic, (order, A cos psi, A sin psi)].
SURFACES = Waviness.SURFACES
#: Surface index of ball 0's own waviness (Waviness.balls); ball j's is BALL_OWN + j.
BALL_OWN = len(SURFACES)

# Per-ball table [config, ball * N_PER_BALL + slot] (ndim 2, the kernels' ``ball_phase`` argument).
PER_BALL_PHASE = 0  # phase offset of the ball waviness [rad]
PER_BALL_RADIUS = 1  # radius deviation Delta d_j / 2 of the ball [m] (ball-size variation)
N_PER_BALL = 2

# Per-ball outputs, the last axis of the ball table.
BALL_OUTPUTS = (
    "Q_inner",
    "Q_outer",
    "beta_inner",
    "beta_outer",
    "delta_inner",
    "delta_outer",
    "film_inner",
    "film_outer",
    "friction_inner",
    "friction_outer",
)
N_BALL_OUTPUTS = len(BALL_OUTPUTS)

# Per-ball warm start, the last axis of the warm-start table: the ball-centre displacement
# (v_y, v_z) [m], and the deflection (inner, outer) [m] with the film at that deflection [m] of
# the last contact solutions (a consistent pair: the film's Newton restarts from it without a pow).
WARM_V = 0
WARM_DELTA = 2
WARM_FILM = 4
N_WARM = 6

#: A contact carrying less than this fraction of the load scale F_s counts as lost.
CONTACT_LOSS_FRACTION = 1e-6

# The per-configuration status codes the kernels write are mwa_kernels._status.Status.
