"""One ball-raceway contact: Hertz law with the load-dependent film (docs/model.md sections 2 and 4).

Geometry of a contact (Eqs. 16-19): the vector from the groove-curvature centre to the ball centre is
d = (Ld0 - kappa h) e0 + r, with e0 = (cos b0, sin b0) and r the displacement part (ball and race);
the deflection is delta = |d| - Ldel0 + h. The two formulations differ only in these constants:
  consistent: Ld0 = L0, Ldel0 = L0 - w, kappa = 0  (film and ball waviness compress the contact);
  paper:      Ld0 = Ldel0 = L0 + p - w, kappa = 1  (Eqs. 13-14 read literally).
The film is h = H Q^-0.067 = Hd delta^-0.1005 with Hd = H K^-0.067 (Eq. 15), held at h_max below
the load of W = 1e-9 (bearing/_film.py): h(delta) = min(Hd delta^-b, h_max), and h_max where Q = 0.
F(delta) = delta - (|d(h)| - Ldel0 + h) is then strictly increasing, so each geometry has one
deflection: open (Q = 0) where even the thickest film leaves a gap, loaded otherwise, with a load
that is continuous in the geometry. The reported film of an open contact is 0 (docs/model.md section 2).
"""

from ._taichi import ti

FILM_DELTA_EXPONENT = 1.5 * 0.067  # h ~ delta^-b since Q ~ delta^1.5 and h ~ Q^-0.067 (bearing/_film.py)
_FILM_ITERATIONS = 50
#: Relative deflection change up to which the film follows by the series of (1 + c)^-b (degree
#: 7: the first omitted term, ~0.012 c^8, is below 1e-17 there) instead of a pow.
_SERIES_RANGE = 1e-2
_ONE_FILM_STEP = 1e-2


def _series_coefficients(order: int) -> list[float]:
    coefficients, a = [1.0], 1.0
    for k in range(1, order + 1):
        a *= -(FILM_DELTA_EXPONENT + k - 1) / k
        coefficients.append(a)
    return coefficients


_FILM_SERIES = _series_coefficients(7)


@ti.func
def _film_ratio(c):
    """(1 + c)^-b by its binomial series (Horner), for |c| <= _SERIES_RANGE."""
    acc = _FILM_SERIES[7]
    for k in ti.static(range(6, -1, -1)):
        acc = acc * c + _FILM_SERIES[k]
    return acc


@ti.dataclass
class Contact:
    """State of one contact and its derivatives with respect to the displacement part r.

    ``load`` Q [N]; ``cos_beta``/``sin_beta`` of the contact angle; ``deflection`` delta [m] (negative
    for an open contact); ``film`` h [m]; ``length`` |d| [m]; ``dload`` dQ/dr [N/m];
    ``dbeta`` d beta/dr [rad/m], ``ddelta`` d delta/dr [-] (film coupling included).
    """

    load: float
    cos_beta: float
    sin_beta: float
    deflection: float
    film: float
    length: float
    dload: ti.math.vec2
    dbeta: ti.math.vec2
    ddelta: ti.math.vec2


@ti.func
def contact(
    r, e0, ld0, ldel0, kappa, stiffness, hd, h_max, delta_min, delta_guess, film_guess, one_step: ti.template()
) -> Contact:
    """Solve the contact relation (film coupled) at displacement part ``r`` and return its state.
    ``delta_min`` = (Hd / h_max)^(1/b), the deflection above which the film thins (host-computed);
    ``delta_guess`` [m] a previous deflection (<= 0: none) and ``film_guess`` [m] the film at it
    (<= 0: unknown), which saves the first iteration's pow. ``one_step`` (compile time, time
    integration): from a known pair, one Newton correction below _ONE_FILM_STEP is taken
    unconfirmed: it leaves ~b (b + 1) h / (2 delta) c^2 < 4e-9 of delta, against the O(step^2) the
    ball's own unconfirmed step leaves (kernels/_ball.py), and the pair stays consistent (the film
    follows the deflection exactly), so nothing accumulates from one right-hand side to the next."""
    b = FILM_DELTA_EXPONENT
    h = h_max  # the film where the load is least; 0 at rest
    d = (ld0 - kappa * h) * e0 + r
    length = d.norm()
    delta = length - ldel0 + h
    mu = 0.0  # -dh/ddelta
    if hd > 0.0 and delta > 0.0:
        # the film thins below h_max only where Hd delta^-b < h_max, i.e. delta > delta_min
        if delta > delta_min:
            # F(delta_cap) >= 0: start right of the root (or at the warm start), never below delta_min
            known = 0  # 1 while h is the film at delta
            if delta_guess > delta_min and delta_guess < delta:
                delta = delta_guess
                if film_guess > 0.0:
                    h, known = film_guess, 1
            warm_pair = known
            for it in range(_FILM_ITERATIONS):
                if known == 0:
                    h = hd * ti.pow(delta, -b)
                known = 0
                if kappa != 0.0:  # only the paper's formulation moves the groove centre with the film
                    d = (ld0 - kappa * h) * e0 + r
                    length = d.norm()
                residual = delta - (length - ldel0 + h)
                inv_delta = 1.0 / delta
                slope = 1.0 + b * h * inv_delta
                if kappa != 0.0:
                    slope = 1.0 + b * h * inv_delta * (1.0 - kappa * d.dot(e0) / length)
                new_delta = ti.max(delta - residual / slope, delta_min)
                change = (new_delta - delta) * inv_delta
                delta = new_delta
                if ti.abs(change) <= _SERIES_RANGE:
                    h *= _film_ratio(change)  # the film at the new delta without a pow
                    known = 1
                # Newton converges quadratically (F'' / F' ~ b (b + 1) h / delta^2 is tiny): a
                # correction below 1e-8 leaves ~1e-19 of delta
                if ti.abs(change) <= 1e-8:
                    break
                if ti.static(one_step):
                    if it == 0 and warm_pair == 1 and ti.abs(change) <= _ONE_FILM_STEP:
                        break
            if known == 0:
                h = hd * ti.pow(delta, -b)
            if kappa != 0.0:
                d = (ld0 - kappa * h) * e0 + r
                length = d.norm()
            mu = b * h / delta
    inv_length = 1.0 / length
    unit = d * inv_length
    normal = ti.math.vec2(-unit[1], unit[0])
    out = Contact(deflection=delta, film=h, length=length, cos_beta=unit[0], sin_beta=unit[1])
    # Implicit derivatives through the film (dh = -mu ddelta, mu = b h / delta where the film thins):
    # ddelta/dr = unit / D, D = 1 + mu (1 - kappa unit.e0); dd/dr = I + kappa mu e0 (unit / D)^T.
    denominator = 1.0 + mu * (1.0 - kappa * unit.dot(e0))
    ddelta = unit * (1.0 / denominator)
    out.ddelta = ddelta
    out.dbeta = (normal + kappa * mu * normal.dot(e0) * ddelta) * inv_length
    if delta > 0.0:
        root = ti.sqrt(delta)
        out.load = stiffness * delta * root  # Q = K delta^1.5
        out.dload = 1.5 * stiffness * root * ddelta
    else:
        out.load = 0.0
        out.film = 0.0
        out.dload = ti.math.vec2(0.0, 0.0)
    return out


@ti.func
def search_dload(ct: Contact, stiffness, floor):
    """dQ/dr for the Newton search direction: exact for a loaded contact; for an open one, the slope
    of a contact closed by ``floor`` [m], so that a step can see the contact it would close. The
    residuals stay exact, so the solution does; only the path to it changes."""
    dload = ct.dload
    if ct.load <= 0.0:
        dload = 1.5 * stiffness * ti.sqrt(floor) * ct.ddelta
    return dload


@ti.func
def limited_friction(friction, traction, saturation, load):
    """(F [N], dF/dQ [-]): the raceway-control friction m = lambda M_g / d_b [N] of Eqs. 20-21 limited by
    the traction mu Q that the contact can carry (``traction`` mu [-], ``load`` Q [N]; docs/model.md,
    Friction): F = m tanh(mu Q / m). Friction needs a normal load: F <= min(m, mu Q), F -> mu Q -> 0 as
    the contact unloads and 0 once it is open, while a loaded contact (mu Q >> m) keeps m exactly: tanh is
    1 to double precision from mu Q / m = layout.FRICTION_SATURATION, i.e. from Q = ``saturation`` [N]
    (host-computed, bearing/_batch.py, so that a loaded contact costs one comparison). Smooth in Q, so the ball's Newton
    iteration stays smooth."""
    f = friction
    slope = 0.0
    if load < saturation:
        t = ti.tanh(traction * load / friction)
        f = friction * t
        slope = traction * (1.0 - t * t)
    return f, slope


@ti.func
def contact_force(ct: Contact, friction, traction, saturation, dload):
    """Force (y, z) that the contact exerts on the ball's inner side of Eqs. 20-21, i.e.
    (Q cos b + F sin b, -Q sin b + F cos b) with F the friction m = lambda M_g / d_b [N] limited by the
    traction mu Q (``limited_friction``), and its 2x2 derivative with respect to the displacement part r,
    given dQ/dr = ``dload``."""
    c, s, q = ct.cos_beta, ct.sin_beta, ct.load
    f, slope = limited_friction(friction, traction, saturation, q)
    force = ti.math.vec2(q * c + f * s, -q * s + f * c)
    d_dq = ti.math.vec2(c + slope * s, -s + slope * c)  # through Q, the friction's share included
    d_dbeta = ti.math.vec2(-q * s + f * c, -q * c - f * s)
    jac = d_dq.outer_product(dload) + d_dbeta.outer_product(ct.dbeta)
    return force, jac
