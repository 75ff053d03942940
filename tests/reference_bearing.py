"""Independent reference for the quasi-static load distribution of one
angular-contact ball bearing (the spec is docs/model.md, sections 1-4).

This is used ONLY by tests to check the fast Taichi implementation. It is
deliberately plain and slow (numpy + scipy, no Taichi) and imports nothing
from ``mwa_kernels``. It is written from docs/model.md alone.

Public entry point: :func:`reference_load_distribution`.

Method
------
Unknowns: the five outer-race DOFs u = [u, v, w, theta_u, theta_v] and, per
ball j, the ball-centre displacement (v_y, v_z) (docs/model.md section 4).

The contact deflections are eliminated exactly, per contact, by a scalar
monotone root solve (safeguarded Newton in ln(delta), then polished in delta):

* Omega > 0: the film h(Q) with Q = K delta^1.5 makes the contact relation
  implicit (docs/model.md section 2). The film is held at h_max = h(W = 1e-9)
  below that load (FILM_MIN_LOAD, the package's README "Film at vanishing
  load"); the relation then has exactly one root delta > 0 unless the
  contact stays open even with the thickest film, where Q = 0 and the
  reported film is 0 (see ``_Contact.solve``).
* Omega = 0: no film; delta is explicit and Q = K max(delta, 0)^1.5.

Residuals: outer-race equilibrium load + f(u) = 0 (Eqs 23-24), and per ball
R1 = R2 = 0 (Eqs 20-21), their friction terms lambda M_g / d_b limited by the
traction each contact can carry, m tanh(mu Q / m) (docs/model.md section 4,
correction; ``traction_coefficient`` mu, absent: the literal equations).

Beyond docs/model.md's paper case (issue 13): a diametral clearance P_d instead of
the contact angle (cos beta0 = 1 - P_d / (2 A_0), A_0 = r_gi + r_go - d_b);
per-ball diameter deviations, an interference of half the deviation at both
contacts in either formulation; each ball's own waviness, read like the
shared ball waviness without the per-ball phase offset. At Omega = 0 (F_c = M_g = 0) the ball equations are
R1 = R2 = 0 <=> Q_i = Q_o and beta_i = beta_o, so the solve uses the
equivalent smooth conditions beta_i - beta_o = 0 and
delta_i - kappa delta_o = 0 (kappa = (K_o/K_i)^(2/3)); they coincide with
R1 = R2 = 0 for a loaded ball and pick a unique ball position (on the line
between the groove centres) for a ball whose contacts are both open, where
R1 = R2 = 0 holds for a whole region of (v_y, v_z). The reported
``residual_max`` always uses the exact R1, R2 and the outer equilibrium.

Everything is scaled: lengths by 1e-6 m (tilts by 1e-6 m / R_o), forces by
the load scale F_s, moments by F_s R_o. Solved with scipy.optimize.root
"hybr" on the coupled system; if that fails (typically balls that nearly
lose contact at speed), fallbacks in turn: a nested solve (race DOFs by
"hybr", each ball's 2x2 equilibrium by damped Newton from several starts),
a continuation in an added axial load, and "lm". Finally polished with
Newton steps on a central finite-difference Jacobian.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize, special

LENGTH_SCALE = 1e-6  # m: scale of displacements and deflections
TARGET_RESIDUAL = 1e-13  # scaled residual aimed at
SUCCESS_RESIDUAL = 1e-12  # scaled residual below which success = True

# Film exponent on delta: h ~ W^-0.067 and W ~ Q ~ delta^1.5 (docs/model.md section 2)
_FILM_W_EXP = -0.067
FILM_MIN_LOAD = 1e-9  # dimensionless load W below which the film stops thickening
_FILM_DELTA_EXP = 1.5 * 0.067  # h ~ delta^-0.1005


# --------------------------------------------------------------------------
# Section 2: Hertz contact constants
# --------------------------------------------------------------------------
def ellipticity_exact(R_x: float, R_y: float) -> float:
    """Ellipticity k = a/b, root of
    (1/R_x - 1/R_y)/(1/R_x + 1/R_y) = [(k^2+1) E - 2 F] / [(k^2-1) E]
    with F, E the complete elliptic integrals of parameter m = 1 - 1/k^2
    (docs/model.md section 2). Solved by brentq."""
    lhs = (1.0 / R_x - 1.0 / R_y) / (1.0 / R_x + 1.0 / R_y)
    if lhs == 0.0:
        return 1.0
    if lhs < 0.0:
        raise ValueError("R_y < R_x: the contact ellipse is not along the groove")

    def f(k):
        m = 1.0 - 1.0 / (k * k)
        F = special.ellipk(m)
        E = special.ellipe(m)
        return ((k * k + 1.0) * E - 2.0 * F) / ((k * k - 1.0) * E) - lhs

    return optimize.brentq(f, 1.0 + 1e-8, 1e5, xtol=1e-14, rtol=1e-15, maxiter=500)


def hertz_constants(R_x: float, R_y: float, E_prime: float, method: str = "exact"):
    """Return (K, k, F, E) for one contact: Q = K delta^1.5 with
    K = pi k E' sqrt(2 E R / (9 F^3)), 1/R = 1/R_x + 1/R_y (docs/model.md section 2)."""
    if method == "exact":
        k = ellipticity_exact(R_x, R_y)
        m = 1.0 - 1.0 / (k * k)
        F = float(special.ellipk(m))
        E = float(special.ellipe(m))
    elif method == "hamrock-brewe":
        k = (R_y / R_x) ** (2.0 / math.pi)
        E = 1.0 + (math.pi / 2.0 - 1.0) * R_x / R_y
        F = math.pi / 2.0 + (math.pi / 2.0 - 1.0) * math.log(R_y / R_x)
    else:
        raise ValueError(f"unknown hertz method {method!r}")
    R = 1.0 / (1.0 / R_x + 1.0 / R_y)
    K = math.pi * k * E_prime * math.sqrt(2.0 * E * R / (9.0 * F**3))
    return K, k, F, E


# --------------------------------------------------------------------------
# Section 1: derived geometry and kinematics
# --------------------------------------------------------------------------
def derived_quantities(p: dict) -> dict:
    """Derived geometry, kinematics, Hertz constants and film prefactors
    (docs/model.md sections 1 and 2)."""
    d_b = float(p["ball_diameter"])
    d_e = float(p["pitch_diameter"])
    r_gi = float(p["inner_groove_radius"])
    r_go = float(p["outer_groove_radius"])
    if p.get("diametral_clearance") is not None:
        # free contact angle of a clearance P_d: the groove centres, A_0 = r_gi + r_go - d_b apart
        # when the ball touches both, are A_0 - P_d / 2 apart radially in the centred position
        A_0 = r_gi + r_go - d_b
        beta0 = math.acos(1.0 - float(p["diametral_clearance"]) / (2.0 * A_0))
    else:
        beta0 = math.radians(float(p["contact_angle_deg"]))
    c0, s0 = math.cos(beta0), math.sin(beta0)
    E = float(p["elastic_modulus"])
    nu = float(p["poisson_ratio"])
    rho = float(p["density"])

    r_b = d_b / 2.0
    gamma = d_b * c0 / d_e
    m_b = rho * math.pi * d_b**3 / 6.0
    I_b = m_b * d_b**2 / 10.0
    R_o = d_e / 2.0 - (r_go - r_b) * c0
    L_i0 = r_gi - r_b
    L_o0 = r_go - r_b

    Omega = float(p["speed_rpm"]) * 2.0 * math.pi / 60.0
    omega_c = 0.5 * (1.0 + gamma) * Omega
    omega_s = (d_e / (2.0 * d_b)) * (1.0 - gamma**2) * Omega
    alpha = math.atan(s0 / (c0 + d_b / d_e))
    F_c = 0.5 * m_b * d_e * omega_c**2
    M_g = I_b * omega_s * omega_c * math.sin(alpha)

    # Hertz (section 2): R_x = r_b (1 -/+ gamma), R_y = r_g r_b / (r_g - r_b)
    E_prime = E / (1.0 - nu**2)
    R_x_i = r_b * (1.0 - gamma)
    R_x_o = r_b * (1.0 + gamma)
    R_y_i = r_gi * r_b / (r_gi - r_b)
    R_y_o = r_go * r_b / (r_go - r_b)
    method = p.get("hertz", "exact")
    K_i, k_i, _, _ = hertz_constants(R_x_i, R_y_i, E_prime, method)
    K_o, k_o, _, _ = hertz_constants(R_x_o, R_y_o, E_prime, method)

    # Film (section 2, Hamrock-Dowson): h = A * W^-0.067, W = Q/(E' R_x^2),
    # A = 2.69 R_x U^0.67 G^0.53 (1 - 0.61 exp(-0.73 k)); h = 0 at Omega = 0.
    # The entrainment speed uses |Omega| (docs/model.md is silent on negative speeds).
    u_ent = abs(Omega) * (d_e**2 - d_b**2 * c0**2) / (4.0 * d_e)
    G = float(p["pressure_viscosity"]) * E_prime

    def film_prefactor(R_x, k):
        if u_ent == 0.0:
            return 0.0
        U = float(p["viscosity"]) * u_ent / (E_prime * R_x)
        return 2.69 * R_x * U**0.67 * G**0.53 * (1.0 - 0.61 * math.exp(-0.73 * k))

    return dict(
        d_b=d_b,
        d_e=d_e,
        beta0=beta0,
        c0=c0,
        s0=s0,
        r_gi=r_gi,
        r_go=r_go,
        r_b=r_b,
        gamma=gamma,
        m_b=m_b,
        I_b=I_b,
        R_o=R_o,
        L_i0=L_i0,
        L_o0=L_o0,
        Omega=Omega,
        omega_c=omega_c,
        omega_s=omega_s,
        alpha=alpha,
        F_c=F_c,
        M_g=M_g,
        E_prime=E_prime,
        R_x_i=R_x_i,
        R_x_o=R_x_o,
        R_y_i=R_y_i,
        R_y_o=R_y_o,
        K_i=K_i,
        K_o=K_o,
        k_i=k_i,
        k_o=k_o,
        u_ent=u_ent,
        A_i=film_prefactor(R_x_i, k_i),
        A_o=film_prefactor(R_x_o, k_o),
        lam_i=float(p["raceway_control_inner"]),
        lam_o=float(p["raceway_control_outer"]),
        # traction coefficient mu: friction limited to m tanh(mu Q / m); None: the literal Eqs. 20-21
        mu=None if p.get("traction_coefficient") is None else float(p["traction_coefficient"]),
    )


def limited_friction(m: float, mu, Q):
    """Raceway-control friction m = lambda M_g / d_b [N] limited by the traction mu Q of the contact
    (docs/model.md section 4, correction): m tanh(mu Q / m), 0 for an open contact; m whatever Q if mu is
    None (the equations as written)."""
    Q = np.asarray(Q, dtype=float)
    if mu is None:
        return np.full_like(Q, m)
    if m <= 0.0:
        return np.zeros_like(Q)
    return m * np.tanh(mu * Q / m)


# --------------------------------------------------------------------------
# Section 3: waviness
# --------------------------------------------------------------------------
def _harmonic_sum(harmonics, argument_fn, n_balls):
    """sum_h A cos(argument_fn(n, theta)) over (order, amplitude, phase) tuples."""
    total = np.zeros(n_balls)
    for order, amplitude, phase in harmonics or []:
        total = total + float(amplitude) * np.cos(argument_fn(float(order), float(phase)))
    return total


def waviness_terms(p: dict, g: dict) -> dict:
    """p_i, p_o (radial), q_i, q_o (axial), w_i, w_o (ball) per ball and the
    ball azimuths phi_j = omega_c t + 2 pi j / N_b (docs/model.md section 3)."""
    N = int(p["n_balls"])
    t = float(p.get("time", 0.0))
    Omega, omega_c, omega_s = g["Omega"], g["omega_c"], g["omega_s"]
    j = np.arange(N)
    phi = omega_c * t + 2.0 * np.pi * j / N
    wav = p.get("waviness") or {}
    offsets = np.asarray(p.get("ball_phase_offsets") or np.zeros(N), dtype=float)
    if offsets.size == 0:
        offsets = np.zeros(N)
    convention = p.get("waviness_phase", "paper")

    if convention == "paper":
        # As printed: no order multiplier on the ball-position phase.
        def race_inner(n, psi):
            return n * omega_c * t + 2.0 * np.pi * j / N + psi

        def race_outer(n, psi):
            return n * (Omega - omega_c) * t + 2.0 * np.pi * j / N + psi

        def ball_inner(n, th):
            return n * omega_s * t + th + offsets

        def ball_outer(n, th):
            return n * omega_s * t + np.pi + th + offsets
    elif convention == "geometric":
        # Surface profile read at the contact point (inner race fixed).
        def race_inner(n, psi):
            return n * phi + psi

        def race_outer(n, psi):
            return n * (phi - Omega * t) + psi

        def ball_inner(n, th):
            return n * omega_s * t + th + offsets

        def ball_outer(n, th):
            return n * (omega_s * t + np.pi) + th + offsets
    else:
        raise ValueError(f"unknown waviness_phase {convention!r}")

    p_i = _harmonic_sum(wav.get("inner_radial"), race_inner, N)
    p_o = _harmonic_sum(wav.get("outer_radial"), race_outer, N)
    q_i = _harmonic_sum(wav.get("inner_axial"), race_inner, N)
    q_o = _harmonic_sum(wav.get("outer_axial"), race_outer, N)
    w_i = _harmonic_sum(wav.get("ball"), ball_inner, N)
    w_o = _harmonic_sum(wav.get("ball"), ball_outer, N)
    # each ball's own waviness (no per-ball offset: its phases are its own), read like the shared one
    for jj, own in enumerate(p.get("ball_own_waviness") or []):
        for order, amplitude, phase in own:
            n, A, th = float(order), float(amplitude), float(phase)
            w_i[jj] += A * math.cos(n * omega_s * t + th)
            if convention == "paper":
                w_o[jj] += A * math.cos(n * omega_s * t + math.pi + th)
            else:
                w_o[jj] += A * math.cos(n * (omega_s * t + math.pi) + th)
    return dict(
        phi=phi, p_i=p_i, p_o=p_o, q_i=q_i, q_o=q_o, w_i=w_i, w_o=w_o, d_zeta=p_o - p_i, d_eta=q_o - q_i
    )  # Eq 12


# --------------------------------------------------------------------------
# Section 4: one contact (inner or outer) for all balls at once
# --------------------------------------------------------------------------
def _stretch(L, a, b, c0, s0):
    """|d| - L for d = L (c0, s0) + (a, b), computed without cancellation
    when L > 0: (|d|^2 - L^2)/(|d| + L) = (2 L (c0 a + s0 b) + a^2 + b^2)/(|d| + L)."""
    dx = L * c0 + a
    dy = L * s0 + b
    norm = np.hypot(dx, dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        accurate = (2.0 * L * (c0 * a + s0 * b) + a * a + b * b) / (norm + L)
    return np.where(L > 0.0, accurate, norm - L), dx, dy, norm


class _Contact:
    """One race's contacts (all balls). Section 4, with the film of section 2.

    consistent: d = L0 (c0, s0) + (a, b), delta = |d| - L0 + h(Q) + w
    paper:      L = L0 + p - h(Q) - w, d = L (c0, s0) + (a, b), delta = |d| - L
    with Q = K delta^1.5 and h(Q) = A (Q / (E' R_x^2))^-0.067 when Omega > 0.
    (a, b) = (-v_y, v_z) for the inner contact and (-zeta + v_y, eta - v_z)
    for the outer one.
    """

    def __init__(self, formulation, L0, p_race, w_ball, K, A, E_prime, R_x, c0, s0, size=0.0):
        self.formulation = formulation
        self.L0 = L0
        self.p_race = p_race
        self.w_ball = w_ball
        # radius deviation of each ball (its size variation): an interference in both formulations,
        # the ball being larger where the races put the groove centres
        self.size = size
        self.K = K
        self.A = A
        self.E_prime = E_prime
        self.R_x = R_x
        self.c0, self.s0 = c0, s0
        self.has_film = A > 0.0
        self.h_max = A * FILM_MIN_LOAD**_FILM_W_EXP  # W = 1e-9

    def film(self, delta):
        """h = A W^-0.067 with W = K delta^1.5 / (E' R_x^2) (delta > 0), written as
        c delta^-0.1005 to avoid underflow of Q; held at h_max = A W_min^-0.067 for
        W <= W_min = 1e-9 and for an open contact (the package's regularisation of the
        formula's divergence at vanishing load, README "Film at vanishing load")."""
        if not self.has_film:
            return np.zeros_like(delta)
        c = self.A * (self.K / (self.E_prime * self.R_x**2)) ** _FILM_W_EXP
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            free = c * np.where(delta > 0.0, delta, 1.0) ** (-_FILM_DELTA_EXP)
        return np.where((delta > 0.0) & (free < self.h_max), free, self.h_max)

    def film_is_capped(self, delta):
        return self.film(delta) >= self.h_max

    def reference_length(self, h):
        """Length L used in the vector d and subtracted from |d|."""
        if self.formulation == "paper":
            return self.L0 + self.p_race - h - self.w_ball
        return self.L0 + np.zeros_like(h)

    def geometry_deflection(self, delta, a, b):
        """Right-hand side of the contact relation delta = S(delta) and its
        log-derivative dS/d(ln delta) (finite even for tiny delta).
        Also returns (h, L, dx, dy)."""
        h = self.film(delta)
        L = self.reference_length(h)
        st, dx, dy, norm = _stretch(L, a, b, self.c0, self.s0)
        dh_dx = np.where(self.film_is_capped(delta), 0.0, -_FILM_DELTA_EXP * h)  # dh/d(ln delta)
        if self.formulation == "paper":
            S = st + self.size
            # d(|d| - L)/dL = cos(beta - beta0) - 1 and dL = -dh
            cos_rel = (dx * self.c0 + dy * self.s0) / norm
            dS_dx = -(cos_rel - 1.0) * dh_dx
        else:
            S = st + h + self.w_ball + self.size
            dS_dx = dh_dx
        return S, dS_dx, h, L, dx, dy

    def solve(self, a, b):
        """delta, Q, beta, h for all balls.

        Omega = 0: delta = S explicitly, Q = K max(delta, 0)^1.5.
        Omega > 0: F(delta) = delta - S(delta) is strictly increasing on
        (0, inf) (consistent: dS = h' <= 0; paper: dS = (1 - cos(beta - beta0)) h'
        <= 0) and -> +inf as delta -> inf; as delta -> 0+ the film is capped
        at h_max, so F(0+) = -S(0+): one root delta > 0 when S(0+) > 0, else
        the contact is open (Q = 0, film reported 0). Solved in x = ln delta
        by safeguarded (bracketed) Newton, then polished by Newton in delta.
        """
        if not self.has_film:
            zero = np.zeros_like(a)
            S, _, h, L, dx, dy = self.geometry_deflection(zero + 1.0, a, b)
            delta = S
            Q = self.K * np.maximum(delta, 0.0) ** 1.5
            return delta, Q, np.arctan2(dy, dx), h, L

        # Thickest film first: a contact that stays open even then carries nothing (h reported 0).
        tiny = np.full(a.shape, 1e-300)
        S_cap, _, _, L_cap, dx_cap, dy_cap = self.geometry_deflection(tiny, a, b)
        open_ = S_cap <= 0.0

        def F_and_dF_dx(x):
            delta = np.exp(x)
            S, dS_dx, *_ = self.geometry_deflection(delta, a, b)
            return delta - S, delta - dS_dx

        n = a.size
        lo = np.full(n, -700.0)  # delta = 1e-304 m
        hi = np.full(n, math.log(1e-3))
        for _ in range(60):  # widen the bracket where needed (never in practice)
            F_hi, _ = F_and_dF_dx(hi)
            if np.all(F_hi > 0.0):
                break
            hi = np.where(F_hi > 0.0, hi, hi + 2.0)
        else:
            raise RuntimeError("contact bracket (upper) not found")
        F_lo, _ = F_and_dF_dx(lo)
        if not np.all((F_lo < 0.0) | open_):
            raise RuntimeError("contact bracket (lower) not found")

        # Starting point from the consistent-form estimate delta = g + c delta^-a
        # (g = film-free deflection, c = h at delta = 1 m): delta ~ g + h(g)
        # for g > 0, else the film-dominated root (c / (-g))^(1/a), capped by
        # the root at g = 0. Only a start: the bracket keeps Newton safe.
        a_exp = _FILM_DELTA_EXP
        c = self.film(np.ones(1))[0]
        S0, _, h0, *_ = self.geometry_deflection(np.ones(n), a, b)
        g0 = S0 - h0 if self.formulation == "consistent" else S0
        with np.errstate(divide="ignore", over="ignore"):
            g_pos = np.maximum(g0, 1e-300)
            start_pos = g_pos + c * g_pos ** (-a_exp)
            start_neg = np.minimum((c / np.maximum(-g0, 1e-300)) ** (1.0 / a_exp), c ** (1.0 / (1.0 + a_exp)))
            x = np.log(np.where(g0 > 0.0, start_pos, start_neg))
        x = np.clip(x, lo + 1e-3, hi - 1e-3)
        self.last_iterations = 0
        for _ in range(300):
            self.last_iterations += 1
            F, dF = F_and_dF_dx(x)
            lo = np.where(F < 0.0, x, lo)
            hi = np.where(F > 0.0, x, hi)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_new = x - F / dF
            outside = ~((x_new >= lo) & (x_new <= hi))
            x_new = np.where(outside, 0.5 * (lo + hi), x_new)
            step = np.where(open_, 0.0, np.abs(x_new - x))
            x = x_new
            if np.all(step <= 1e-13 * np.maximum(1.0, np.abs(x))):
                break
        else:
            raise RuntimeError("contact deflection did not converge")

        # polish in delta itself (x = ln delta only resolves delta to ~2e-15)
        delta = np.exp(x)
        for _ in range(2):
            S, dS_dx, *_ = self.geometry_deflection(delta, a, b)
            delta_new = delta - delta * (delta - S) / (delta - dS_dx)
            delta = np.where(delta_new > 0.0, delta_new, delta)
        S, _, h, L, dx, dy = self.geometry_deflection(delta, a, b)
        Q = self.K * delta**1.5
        delta = np.where(open_, S_cap, delta)
        Q = np.where(open_, 0.0, Q)
        h = np.where(open_, 0.0, h)
        L = np.where(open_, L_cap, L)
        dx, dy = np.where(open_, dx_cap, dx), np.where(open_, dy_cap, dy)
        return delta, Q, np.arctan2(dy, dx), h, L


# --------------------------------------------------------------------------
# Section 4: the whole bearing
# --------------------------------------------------------------------------
class _Bearing:
    def __init__(self, p: dict):
        self.p = p
        self.g = derived_quantities(p)
        self.N = int(p["n_balls"])
        self.wav = waviness_terms(p, self.g)
        g, wav = self.g, self.wav
        self.formulation = p.get("formulation", "consistent")
        if self.formulation not in ("consistent", "paper"):
            raise ValueError(f"unknown formulation {self.formulation!r}")
        sizes = np.asarray(p.get("ball_diameter_deviations") or np.zeros(self.N), dtype=float) / 2.0
        self.size = sizes
        self.inner = _Contact(
            self.formulation,
            g["L_i0"],
            wav["p_i"],
            wav["w_i"],
            g["K_i"],
            g["A_i"],
            g["E_prime"],
            g["R_x_i"],
            g["c0"],
            g["s0"],
            sizes,
        )
        self.outer = _Contact(
            self.formulation,
            g["L_o0"],
            wav["p_o"],
            wav["w_o"],
            g["K_o"],
            g["A_o"],
            g["E_prime"],
            g["R_x_o"],
            g["c0"],
            g["s0"],
            sizes,
        )
        self.load = np.asarray(p["load"], dtype=float).reshape(5)
        R_o = g["R_o"]
        self.F_s = max(
            abs(self.load[0]),
            abs(self.load[1]),
            abs(self.load[2]),
            abs(self.load[3]) / R_o,
            abs(self.load[4]) / R_o,
            self.N * g["F_c"],
        )
        if self.F_s == 0.0:
            self.F_s = 1.0  # degenerate (no load at rest): any scale will do
        # unknown scaling: lengths by LENGTH_SCALE, tilts by LENGTH_SCALE / R_o
        self.x_scale = np.concatenate([[LENGTH_SCALE] * 3, [LENGTH_SCALE / R_o] * 2, [LENGTH_SCALE] * (2 * self.N)])
        self.kappa = (g["K_o"] / g["K_i"]) ** (2.0 / 3.0)
        self.at_rest = g["A_i"] == 0.0 and g["F_c"] == 0.0 and g["M_g"] == 0.0

    # ---- per-ball geometry, Eqs 4-5, 12, 16-19
    def race_offsets(self, disp):
        g, wav = self.g, self.wav
        u, v, w, tu, tv = disp
        phi = wav["phi"]
        zeta = u * np.cos(phi) + v * np.sin(phi) + wav["d_zeta"]
        eta = w + g["R_o"] * (tu * np.sin(phi) - tv * np.cos(phi)) + wav["d_eta"]
        return zeta, eta

    def evaluate(self, disp, vy, vz) -> dict:
        g = self.g
        zeta, eta = self.race_offsets(disp)
        d_i, Q_i, b_i, h_i, L_i = self.inner.solve(-vy, vz)
        d_o, Q_o, b_o, h_o, L_o = self.outer.solve(-zeta + vy, eta - vz)

        # Ball equilibrium, Eqs 20-21, the friction limited by the traction each contact can carry
        fi = limited_friction(g["lam_i"] * g["M_g"] / g["d_b"], g["mu"], Q_i)
        fo = limited_friction(g["lam_o"] * g["M_g"] / g["d_b"], g["mu"], Q_o)
        R1 = Q_i * np.cos(b_i) - Q_o * np.cos(b_o) + fi * np.sin(b_i) - fo * np.sin(b_o) + g["F_c"]
        R2 = -Q_i * np.sin(b_i) + Q_o * np.sin(b_o) + fi * np.cos(b_i) - fo * np.cos(b_o)

        # Force on the outer race per ball, Eq 22, and restoring force, Eq 23
        Q_y = Q_o * np.cos(b_o) + fo * np.sin(b_o)
        Q_z = -Q_o * np.sin(b_o) + fo * np.cos(b_o)
        Q_t = fo * g["r_go"]
        phi = self.wav["phi"]
        arm = g["R_o"] * Q_z + Q_t
        f = np.array(
            [
                np.sum(Q_y * np.cos(phi)),
                np.sum(Q_y * np.sin(phi)),
                np.sum(Q_z),
                np.sum(arm * np.sin(phi)),
                -np.sum(arm * np.cos(phi)),
            ]
        )
        return dict(
            delta_i=d_i,
            delta_o=d_o,
            Q_i=Q_i,
            Q_o=Q_o,
            beta_i=b_i,
            beta_o=b_o,
            h_i=h_i,
            h_o=h_o,
            L_i=L_i,
            L_o=L_o,
            R1=R1,
            R2=R2,
            f=f,
            zeta=zeta,
            eta=eta,
            F_i=fi,
            F_o=fo,
        )

    # ---- scaled unknowns / residuals
    def unpack(self, z):
        x = z * self.x_scale
        return x[:5], x[5 : 5 + self.N], x[5 + self.N :]

    def pack(self, disp, vy, vz):
        return np.concatenate([disp, vy, vz]) / self.x_scale

    def outer_residual(self, f):
        r = (self.load + f) / self.F_s
        r[3:] /= self.g["R_o"]
        return r

    def exact_residual(self, z):
        s = self.evaluate(*self.unpack(z))
        return np.concatenate([self.outer_residual(s["f"]), s["R1"] / self.F_s, s["R2"] / self.F_s])

    def solve_residual(self, z):
        """Residual driven to zero. At rest the ball equations are replaced by
        the equivalent beta_i = beta_o, delta_i = kappa delta_o (module doc)."""
        if not self.at_rest:
            return self.exact_residual(z)
        s = self.evaluate(*self.unpack(z))
        G1 = s["beta_i"] - s["beta_o"]  # rad; ~ (length / 1e-4 m)
        G2 = (s["delta_i"] - self.kappa * s["delta_o"]) / LENGTH_SCALE
        return np.concatenate([self.outer_residual(s["f"]), G1 * 1e2, G2])

    # ---- initial guess
    def ball_on_centre_line(self, disp):
        """Each ball on the line between its groove centres, film ignored,
        delta_i / delta_o split so that K_i delta_i^1.5 = K_o delta_o^1.5."""
        g = self.g
        zeta, eta = self.race_offsets(disp)
        zero = np.zeros(self.N)
        Li = self.inner.reference_length(zero)  # L_i0, or L_i0 + p_i - w_i (paper)
        Lo = self.outer.reference_length(zero)
        if self.formulation == "paper":
            e_i, e_o = zero + self.size, zero + self.size
        else:
            e_i, e_o = self.wav["w_i"] + self.size, self.wav["w_o"] + self.size
        Dx = (Li + Lo) * g["c0"] - zeta
        Dy = (Li + Lo) * g["s0"] + eta
        Dn = np.hypot(Dx, Dy)
        delta_t = Dn - Li - Lo + e_i + e_o
        delta_i = delta_t * self.kappa / (1.0 + self.kappa)
        l_i = delta_i + Li - e_i
        vy = Li * g["c0"] - l_i * Dx / Dn
        vz = l_i * Dy / Dn - Li * g["s0"]
        return vy, vz

    def initial_guess(self):
        """Axial w from all balls equally loaded on the nominal line:
        N_b K_eff delta(w)^1.5 sin beta(w) = target, other DOFs 0."""
        g = self.g
        L = g["L_i0"] + g["L_o0"]
        K_eff = (g["K_i"] ** (-2.0 / 3.0) + g["K_o"] ** (-2.0 / 3.0)) ** (-1.5)
        F_u, F_v, F_w, M_u, M_v = self.load
        target = max(F_w, math.hypot(F_u, F_v), math.hypot(M_u, M_v) / g["R_o"])

        def axial(w):
            dx, dy = L * g["c0"], L * g["s0"] + w
            delta = max(math.hypot(dx, dy) - L, 0.0)
            return self.N * K_eff * delta**1.5 * math.sin(math.atan2(dy, dx)) - target

        w = 0.0
        if target > 0.0:
            hi = 1e-6
            while axial(hi) < 0.0:
                hi *= 2.0
            w = optimize.brentq(axial, 0.0, hi, xtol=1e-18)
        disp = np.array([0.0, 0.0, w, 0.0, 0.0])
        vy, vz = self.ball_on_centre_line(disp)
        return self.pack(disp, vy, vz)


# --------------------------------------------------------------------------
# Fallback: nested solve (balls solved for a given race displacement)
# --------------------------------------------------------------------------
def _ball_residuals(b, disp, vy, vz):
    """Scaled ball residuals (N_b, 2): R1, R2 / F_s (Eqs 20-21)."""
    s = b.evaluate(disp, vy, vz)
    return np.stack([s["R1"], s["R2"]], axis=1) / b.F_s


def _ball_newton(b, disp, vy, vz, max_iter=40, tol=2e-15):
    """Damped Newton on every ball's 2x2 equilibrium at once (the balls are
    independent for a given race displacement), with a central-difference
    2x2 Jacobian per ball and per-ball backtracking on |R_j|. A ball stops
    when |R_j| < tol or when no step along its Newton direction helps."""
    ell = LENGTH_SCALE
    eps = 1e-4 * ell
    with np.errstate(all="ignore"):
        r = _ball_residuals(b, disp, vy, vz)
        nr = np.linalg.norm(r, axis=1)
        active = np.isfinite(nr) & (nr >= tol)
        for _ in range(max_iter):
            if not np.any(active):
                break
            J = np.empty((b.N, 2, 2))
            J[:, :, 0] = (_ball_residuals(b, disp, vy + eps, vz) - _ball_residuals(b, disp, vy - eps, vz)) * (
                ell / (2 * eps)
            )
            J[:, :, 1] = (_ball_residuals(b, disp, vy, vz + eps) - _ball_residuals(b, disp, vy, vz - eps)) * (
                ell / (2 * eps)
            )
            step = -np.einsum("nij,nj->ni", np.linalg.pinv(J), r) * ell
            t = np.ones(b.N)
            todo = active.copy()
            for _ in range(25):
                vy_try = np.where(todo, vy + t * step[:, 0], vy)
                vz_try = np.where(todo, vz + t * step[:, 1], vz)
                r_try = _ball_residuals(b, disp, vy_try, vz_try)
                n_try = np.linalg.norm(r_try, axis=1)
                ok = todo & np.isfinite(n_try) & (n_try < nr)
                vy, vz = np.where(ok, vy_try, vy), np.where(ok, vz_try, vz)
                r[ok], nr[ok] = r_try[ok], n_try[ok]
                todo &= ~ok
                if not np.any(todo):
                    break
                t = np.where(todo, 0.5 * t, t)
            active &= ~todo & (nr >= tol)  # stalled balls stop too
    return vy, vz, nr


def _ball_starts(b, disp):
    """Starting ball positions: on the line of groove centres, and pressed on
    the outer groove only (Q_o = F_c, at the nominal and at zero angle)."""
    g = b.g
    starts = [b.ball_on_centre_line(disp)]
    zeta, eta = b.race_offsets(disp)
    zero = np.zeros(b.N)
    Lo = b.outer.reference_length(zero)
    e_o = (zero if b.formulation == "paper" else b.wav["w_o"]) + b.size
    length = Lo + (g["F_c"] / g["K_o"]) ** (2.0 / 3.0) - e_o
    for angle in (g["beta0"], 0.0):
        dx, dy = length * math.cos(angle), length * math.sin(angle)
        starts.append((dx - Lo * g["c0"] + zeta, Lo * g["s0"] + eta - dy))
    return starts


class _NestedSolver:
    """Race DOFs as the only unknowns; balls solved inside (warm-started)."""

    def __init__(self, b):
        self.b = b
        self.vy, self.vz = None, None

    def balls(self, disp):
        b = self.b
        if b.at_rest:  # exact: on the line of centres (module doc)
            return b.ball_on_centre_line(disp)
        best = None
        candidates = ([] if self.vy is None else [(self.vy, self.vz)]) + _ball_starts(b, disp)
        for vy0, vz0 in candidates:
            vy, vz, nr = _ball_newton(b, disp, vy0.copy(), vz0.copy())
            if best is None:
                best = [vy, vz, nr]
            else:
                better = nr < best[2]
                best = [np.where(better, vy, best[0]), np.where(better, vz, best[1]), np.where(better, nr, best[2])]
            if np.all(best[2] < 1e-14):
                break
        self.vy, self.vz = best[0], best[1]
        return best[0], best[1]

    def residual(self, zu):
        disp = zu * self.b.x_scale[:5]
        vy, vz = self.balls(disp)
        return self.b.outer_residual(self.b.evaluate(disp, vy, vz)["f"])

    def solve(self, z0):
        b = self.b
        zu0 = z0[:5].copy()
        with np.errstate(all="ignore"):
            sol = optimize.root(self.residual, zu0, method="hybr", options=dict(xtol=1e-15, maxfev=150))
        disp = sol.x * b.x_scale[:5]
        vy, vz = self.balls(disp)
        return b.pack(disp, vy, vz)


def _newton_polish(fun, z, max_steps=8, fd_step=1e-6):
    """Newton steps with a central finite-difference Jacobian (scaled space),
    backtracking if a step does not reduce max |r|."""
    r = fun(z)
    best = np.max(np.abs(r))
    for _ in range(max_steps):
        if best < 1e-15:
            break
        n = z.size
        J = np.empty((r.size, n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = fd_step
            J[:, k] = (fun(z + e) - fun(z - e)) / (2.0 * fd_step)
        dz = np.linalg.lstsq(J, -r, rcond=None)[0]
        improved = False
        t = 1.0
        for _ in range(10):
            z_try = z + t * dz
            r_try = fun(z_try)
            m = np.max(np.abs(r_try))
            if np.isfinite(m) and m < best:
                z, r, best, improved = z_try, r_try, m, True
                break
            t *= 0.5
        if not improved:
            break
    return z


def _size(b, z):
    """max |scaled residual| of the system being solved (inf if undefined)."""
    with np.errstate(all="ignore"):
        try:
            r = b.solve_residual(z)
        except (RuntimeError, FloatingPointError):
            return np.inf
    m = float(np.max(np.abs(r)))
    return m if np.isfinite(m) else np.inf


def _solve(b, z0, allow_lm=True):
    """scipy.optimize.root: "hybr", then (if allowed and needed) "lm" from
    the better of the start and the hybr result."""
    fun = b.solve_residual
    candidates = [z0]
    with np.errstate(all="ignore"):
        try:
            sol = optimize.root(fun, z0, method="hybr", options=dict(xtol=1e-15, maxfev=100 * (z0.size + 1)))
            candidates.append(sol.x)
        except RuntimeError:
            pass
        best = min(candidates, key=lambda z: _size(b, z))
        if allow_lm and _size(b, best) > 1e-10:
            try:
                sol = optimize.root(fun, best, method="lm", options=dict(xtol=1e-15, ftol=1e-15, maxiter=2000))
                candidates.append(sol.x)
            except RuntimeError:
                pass
    return min(candidates, key=lambda z: _size(b, z))


def _solve_by_continuation(b, n_stages=12):
    """Solve with load + s E e_w for s = 1, 1/2, ..., 2^-(n_stages-1), 0,
    E = max(F_s, 10 N_b F_c), each stage started from the previous one."""
    target = b.load.copy()
    extra = max(b.F_s, 10.0 * b.N * b.g["F_c"])
    z = None
    try:
        for s in [2.0**-k for k in range(n_stages)] + [0.0]:
            b.load = target + np.array([0.0, 0.0, s * extra, 0.0, 0.0])
            z = _solve(b, b.initial_guess() if z is None else z)
    finally:
        b.load = target
    return z


def reference_load_distribution(p: dict, x0: dict | None = None) -> dict:
    """Quasi-static load distribution of one bearing (docs/model.md sections 1-4).

    p: parameter dict (see module docs / docs/model.md); x0: optional start with
    keys "displacement" (5,), "v" (N_b, 2) (deltas, if given, are not needed:
    they are eliminated exactly). Returns a dict of results (SI units).
    """
    b = _Bearing(p)
    N = b.N
    if x0 is not None:
        disp0 = np.asarray(x0["displacement"], dtype=float).reshape(5)
        v0 = np.asarray(x0["v"], dtype=float).reshape(N, 2)
        z0 = b.pack(disp0, v0[:, 0], v0[:, 1])
    else:
        z0 = b.initial_guess()

    # 1) hybr from the start point
    z = _solve(b, z0, allow_lm=False)
    if _size(b, z) > 1e-10:
        # 2) nested: race DOFs outside, every ball's equilibrium solved inside
        #    by damped Newton from several starts; then the coupled system
        z_n = _NestedSolver(b).solve(z0)
        z_n = _solve(b, z_n, allow_lm=False)
        z = min([z, z_n], key=lambda zz: _size(b, zz))
    if _size(b, z) > 1e-10:
        # 3) continuation in an added axial load, from a well-loaded bearing
        #    (where the initial guess is good) down to the actual load
        z_c = _solve_by_continuation(b)
        z = min([z, z_c], key=lambda zz: _size(b, zz))
    if _size(b, z) > 1e-10:
        # 4) lm from the best point so far
        z = _solve(b, z, allow_lm=True)
    if _size(b, z) > TARGET_RESIDUAL:
        z = _newton_polish(b.solve_residual, z)

    disp, vy, vz = b.unpack(z)
    s = b.evaluate(disp, vy, vz)
    r_exact = b.exact_residual(z)
    residual_max = float(np.max(np.abs(r_exact)))
    g, wav = b.g, b.wav
    return dict(
        K_inner=g["K_i"],
        K_outer=g["K_o"],
        ellipticity_inner=g["k_i"],
        ellipticity_outer=g["k_o"],
        displacement=disp.copy(),
        v=np.column_stack([vy, vz]),
        Q_inner=s["Q_i"],
        Q_outer=s["Q_o"],
        beta_inner=s["beta_i"],
        beta_outer=s["beta_o"],
        delta_inner=s["delta_i"],
        delta_outer=s["delta_o"],
        film_inner=s["h_i"],
        film_outer=s["h_o"],
        friction_inner=s["F_i"],
        friction_outer=s["F_o"],
        force=s["f"],
        residual_max=residual_max,
        load_scale=b.F_s,
        contact_angle=g["beta0"],
        success=bool(residual_max < SUCCESS_RESIDUAL),
        omega_cage=g["omega_c"],
        omega_spin=g["omega_s"],
        F_c=g["F_c"],
        M_g=g["M_g"],
        p_i=wav["p_i"],
        p_o=wav["p_o"],
        q_i=wav["q_i"],
        q_o=wav["q_o"],
        w_i=wav["w_i"],
        w_o=wav["w_o"],
        phi=wav["phi"],
        zeta=s["zeta"],
        eta=s["eta"],
        R_o=g["R_o"],
    )
