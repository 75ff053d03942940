"""Draw the schematic of the 13-DOF wheel model (docs/model.md section 5) into docs/model_schematic.png.

A section through the axis in the X-Z plane: the flywheel, the spindle and the bracket with their degrees of
freedom, the two bearings at z = -l1 and z = +l2, and every spring of K1 where mwa_kernels/system/_model.py
puts it (the Y springs lie behind the X ones). Not to scale.

    .venv/bin/python docs/figures/model_schematic.py [OUTPUT.png]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Arc, Circle, FancyArrowPatch, Polygon, Rectangle

OUTPUT = Path(__file__).resolve().parents[1] / "model_schematic.png"

# drawing units, not to scale: the axis at x = 0, the flywheel centre at z = 0, l1 = l2 = L
L = 3.0
SPINDLE_HALF = 0.5
INNER_RACE = (0.5, 0.74)  # radial extent of the inner race, on the spindle
BALL_X, BALL_R = 1.1, 0.34  # ball centre and radius
OUTER_RACE = (1.46, 1.7)  # radial extent of the outer race, in the flywheel hub
HUB = (1.7, 2.3)
RIM = (5.3, 6.3)
BETA0 = math.radians(15.0)
SPINDLE_Z = (-5.4, 4.8)  # spindle ends: the bracket below, the housing above
SUPPORT_LOW, SUPPORT_HIGH = -4.95, 4.3  # heights at which the support springs are drawn

FLYWHEEL, SPINDLE, BRACKET = "#c6dbef", "#d9d9d9", "#fdd0a2"
RACE_TURNING, RACE_FIXED, CONTACT = "#2171b5", "#525252", "#cb181d"
LINK = "#252525"
TEXT = dict(fontsize=9.5, color="#111111")


def spring_and_damper(ax, start, end, offset=0.22, coils=6):
    """A spring with a dashpot in parallel from ``start`` to ``end`` (every structural spring of K1 has its
    damper: C1 = varsigma K1)."""
    (x0, y0), (x1, y1) = start, end
    length = math.hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length

    def at(s, n):  # the point s along the link and n across it
        return x0 + ux * s - uy * n, y0 + uy * s + ux * n

    def line(*points, lw=1.1):
        ax.plot(*zip(*points), color=LINK, lw=lw, solid_capstyle="butt")

    for s in (0.0, length):  # the branches meet on a short bar at each end
        line(at(s, -offset), at(s, offset), lw=1.3)
    lead = 0.18 * length
    zigzag = [at(0.0, offset), at(lead, offset)]
    zigzag += [
        at(lead + (length - 2 * lead) * k / (2 * coils), offset + (0.13 if k % 2 else -0.13))
        for k in range(1, 2 * coils)
    ]
    line(*zigzag, at(length - lead, offset), at(length, offset))
    mid, half = 0.5 * length, 0.1  # dashpot: a rod and piston into a cylinder open towards the start
    line(at(0.0, -offset), at(mid + 0.05, -offset))
    line(at(mid + 0.05, -offset - 0.8 * half), at(mid + 0.05, -offset + 0.8 * half), lw=1.5)
    line(
        at(mid - 0.12, -offset - half),
        at(mid + 0.3, -offset - half),
        at(mid + 0.3, -offset + half),
        at(mid - 0.12, -offset + half),
    )
    line(at(mid + 0.3, -offset), at(length, -offset))


def hatch(ax, x0, x1, y, below=True, step=0.25):
    """A fixed support: a line hatched on the side away from the model."""
    ax.plot([x0, x1], [y, y], color="black", lw=1.6)
    sign = -1 if below else 1
    for k in range(int((x1 - x0) / step)):
        x = x0 + k * step
        ax.plot([x, x + 0.8 * step], [y, y + sign * 0.8 * step], color="black", lw=0.8)


def wall(ax, x, y0, y1, step=0.25):
    """A fixed wall to the right of ``x``."""
    ax.plot([x, x], [y0, y1], color="black", lw=1.6)
    for k in range(int((y1 - y0) / step)):
        y = y0 + k * step
        ax.plot([x, x + 0.8 * step], [y, y + 0.8 * step], color="black", lw=0.8)


def bearing(ax, z, upper):
    """Both sides of a bearing at height z: the inner race on the spindle (fixed), the outer race in the hub
    (turning), a ball and its contact line at beta0. Positive w (the flywheel up) loads the lower bearing,
    whose outer race holds the ball from below; the upper bearing is turned half a turn about X (face to face)."""
    rise = 1.0 if upper else -1.0  # the contact line rises (upper) or falls (lower) from the inner race outward
    for side in (1, -1):
        ax.add_patch(
            Rectangle((side * INNER_RACE[0], z - 0.5), side * (INNER_RACE[1] - INNER_RACE[0]), 1.0, fc=RACE_FIXED)
        )
        ax.add_patch(
            Rectangle((side * OUTER_RACE[0], z - 0.5), side * (OUTER_RACE[1] - OUTER_RACE[0]), 1.0, fc=RACE_TURNING)
        )
        ax.add_patch(Circle((side * BALL_X, z), BALL_R, fc="white", ec="black", lw=1.0))
        reach = BALL_R + 0.1
        dx, dz = math.cos(BETA0) * reach, rise * math.sin(BETA0) * reach
        ax.plot([side * (BALL_X - dx), side * (BALL_X + dx)], [z - dz, z + dz], color=CONTACT, lw=1.3)


def bearing_detail(ax, centre):
    """The right side of the upper bearing, enlarged: which race turns, and the contact angle beta0."""
    cx, cz = centre
    r = 0.75
    ax.text(cx, cz + 1.45, "upper bearing, right side (enlarged)", ha="center", va="bottom", fontsize=9)
    ax.add_patch(Rectangle((cx - r - 0.65, cz - 1.1), 0.6, 2.2, fc=RACE_FIXED))
    ax.add_patch(Rectangle((cx + r + 0.05, cz - 1.1), 0.6, 2.2, fc=RACE_TURNING))
    ax.add_patch(Circle((cx, cz), r, fc="white", ec="black", lw=1.0))
    ux, uz = math.cos(BETA0), math.sin(BETA0)
    ax.plot(
        [cx - (r + 0.05) * ux, cx + (r + 0.05) * ux],
        [cz - (r + 0.05) * uz, cz + (r + 0.05) * uz],
        color=CONTACT,
        lw=1.4,
    )
    ax.plot([cx, cx + r + 0.4], [cz, cz], color=CONTACT, lw=0.7, ls=":")
    ax.add_patch(Arc((cx, cz), 1.3, 1.3, theta1=0, theta2=math.degrees(BETA0), color=CONTACT, lw=1.0))
    ax.text(cx + 0.3, cz + 0.2, r"$\beta_0$", color=CONTACT, fontsize=10, ha="left", va="bottom")
    ax.text(cx - r - 0.35, cz - 1.2, "inner race\nfixed", ha="center", va="top", fontsize=8.5)
    ax.text(cx + r + 0.35, cz - 1.2, "outer race\nturns at $\\Omega$", ha="center", va="top", fontsize=8.5)
    ax.text(cx, cz - 0.85, "ball", ha="center", va="top", fontsize=8.5)


def arrow(ax, start, end, style="-|>", scale=12, **kw):
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle=style, mutation_scale=scale, **{"color": "black", **kw}))


def draw(output: Path = OUTPUT) -> Path:
    """Draw the schematic into ``output`` (PNG) and return its path."""
    fig = Figure(figsize=(12.0, 10.6))  # no pyplot: nothing global changes when a test draws it
    ax = fig.subplots()
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_xlim(-11.0, 12.4)
    ax.set_ylim(-10.6, 8.3)

    # fixed parts: the base, the wall the bracket is tied to, the housing
    base_z = -8.3
    hatch(ax, -3.4, 6.3, base_z)
    ax.text(1.4, base_z - 0.55, "fixed base (the spacecraft)", ha="center", va="top", **TEXT)
    wall(ax, 5.3, base_z, -4.9)
    hatch(ax, -2.8, 2.9, 6.6, below=False)
    wall(ax, 2.9, 3.7, 6.6)
    ax.text(3.5, 6.95, "housing (fixed to the base)", ha="left", va="bottom", **TEXT)

    # the flywheel: rim, web and hub (the outer races sit in the hub); one outline per side
    for side in (1, -1):
        x_hub_in, x_hub_out, x_rim_in, x_rim_out = (side * v for v in (*HUB, *RIM))
        outline = [
            (x_hub_in, -L - 0.7),
            (x_hub_out, -L - 0.7),
            (x_hub_out, -0.32),
            (x_rim_in, -0.32),
            (x_rim_in, -1.25),
            (x_rim_out, -1.25),
            (x_rim_out, 1.25),
            (x_rim_in, 1.25),
            (x_rim_in, 0.32),
            (x_hub_out, 0.32),
            (x_hub_out, L + 0.7),
            (x_hub_in, L + 0.7),
        ]
        ax.add_patch(Polygon(outline, closed=True, fc=FLYWHEEL, ec="black"))

    # the spindle (stationary) and the axis
    ax.add_patch(
        Rectangle((-SPINDLE_HALF, SPINDLE_Z[0]), 2 * SPINDLE_HALF, SPINDLE_Z[1] - SPINDLE_Z[0], fc=SPINDLE, ec="black")
    )
    ax.plot([0, 0], [base_z + 0.3, 7.3], color="#555555", lw=0.8, ls=(0, (8, 3, 2, 3)))

    bearing(ax, L, upper=True)
    bearing(ax, -L, upper=False)

    # the bracket: a cup round the spindle's lower end
    top, floor, bottom, outer, inner = -4.35, -6.9, -7.35, 2.6, 2.2
    cup = [
        (-outer, top),
        (-outer, bottom),
        (outer, bottom),
        (outer, top),
        (inner, top),
        (inner, floor),
        (-inner, floor),
        (-inner, top),
    ]
    ax.add_patch(Polygon(cup, closed=True, fc=BRACKET, ec="black"))

    # the springs of K1, each with its damper
    spring_and_damper(ax, (SPINDLE_HALF, SUPPORT_LOW), (inner, SUPPORT_LOW))  # k_x1 (k_y1): spindle - bracket
    ax.text(1.35, SUPPORT_LOW + 0.55, r"$k_{x1}\ (k_{y1})$", ha="center", va="bottom", **TEXT)
    spring_and_damper(ax, (0.0, floor), (0.0, SPINDLE_Z[0]), offset=0.2)  # k_sz = k_z1: spindle - bracket, axial
    ax.text(0.45, 0.5 * (floor + SPINDLE_Z[0]), r"$k_{sz} = k_{z1}$", ha="left", va="center", **TEXT)
    spring_and_damper(ax, (SPINDLE_HALF, SUPPORT_HIGH), (2.9, SUPPORT_HIGH))  # k_x2 (k_y2): spindle - housing
    ax.text(1.7, SUPPORT_HIGH + 0.55, r"$k_{x2}\ (k_{y2})$", ha="center", va="bottom", **TEXT)
    spring_and_damper(ax, (outer, -5.9), (5.3, -5.9))  # k_fx (k_fy): bracket - base
    ax.text(3.95, -5.35, r"$k_{fx}\ (k_{fy})$", ha="center", va="bottom", **TEXT)
    spring_and_damper(ax, (-1.2, base_z), (-1.2, bottom), offset=0.2)  # k_fz: bracket - base
    ax.text(-1.65, 0.5 * (base_z + bottom), r"$k_{fz}$", ha="right", va="center", **TEXT)
    # where the spindle's supports act: in the bearing planes (K1's l1 and l2 terms)
    for z_drawn, z_acts in ((SUPPORT_HIGH, L), (SUPPORT_LOW, -L)):
        ax.plot([0.28, 0.28], [z_drawn, z_acts], color="black", lw=0.8, ls=(0, (2, 2)))
        ax.plot([0.28, SPINDLE_HALF], [z_drawn, z_drawn], color="black", lw=0.8, ls=(0, (2, 2)))
        ax.plot([0.28], [z_acts], marker="o", ms=5, color="black")
    # the spindle's axial-lateral coupling: off-diagonal terms of K1 between w_s and u_s (v_s), no spring
    ax.text(
        -2.8, -4.05, r"$k_{sxz}\ (k_{syz})$: couple $w_s$" "\n" r"with $u_s$ ($v_s$)", ha="right", va="center", **TEXT
    )
    ax.plot([-2.75, -0.5], [-4.05, -4.05], color="#555555", lw=0.7)
    # levels and the dimensions l1, l2
    for z, name in ((L, r"$z = +l_2$"), (0.0, r"$z = 0$"), (-L, r"$z = -l_1$")):
        ax.plot([-9.0, -0.6], [z, z], color="#969696", lw=0.7, ls=":")
        ax.text(-9.15, z, name, ha="right", va="center", **TEXT)
    for z1, name in ((L, r"$l_2$"), (-L, r"$l_1$")):
        arrow(ax, (-7.6, 0.0), (-7.6, z1), style="<|-|>", scale=10, lw=0.9)
        ax.text(-7.8, 0.5 * z1, name, ha="right", va="center", fontsize=12)

    # the bodies, their inertias and degrees of freedom
    ax.text(
        6.9,
        1.75,
        "flywheel  $m_{fw}, I_d, I_p$\n$u_{fw}, v_{fw}, w_{fw}, \\theta_{u,fw}, \\theta_{v,fw}$",
        ha="left",
        va="center",
        **TEXT,
    )
    ax.plot([6.1, 6.8], [1.05, 1.6], color="#555555", lw=0.7)
    ax.text(
        -4.9,
        4.55,
        "spindle (does not turn)  $m_s, I_{sd}$\n$u_s, v_s, w_s, \\theta_{u,s}, \\theta_{v,s}$",
        ha="center",
        va="bottom",
        **TEXT,
    )
    ax.plot([-2.6, -0.5], [4.45, 4.45], color="#555555", lw=0.7)
    ax.text(-2.95, -6.0, "bracket  $m_f$\n$u_f, v_f, w_f$", ha="right", va="center", **TEXT)
    ax.text(
        0.0, -0.55, "O", ha="center", va="top", fontsize=8, color="#555555", bbox=dict(fc="white", ec="none", pad=0.5)
    )

    # the bearings, and which race turns
    ax.text(
        6.9,
        L,
        "upper bearing U, at $z = +l_2$\n(turned half a turn about X:\nface to face with L)",
        ha="left",
        va="center",
        **TEXT,
    )
    ax.text(6.9, -L, "lower bearing L, at $z = -l_1$", ha="left", va="center", **TEXT)
    for z in (L, -L):
        ax.plot([OUTER_RACE[1] + 0.75, 6.8], [z, z], color="#555555", lw=0.7)
    ax.text(
        6.9,
        -0.2,
        "outer races in the flywheel, turning at $\\Omega$;\ninner races fixed on the spindle.\n"
        "$N_b$ balls per bearing, Hertz contacts\n$Q = K\\delta^{3/2}$ with the EHL film,\n"
        "contact angle $\\beta_0$, axial preload $F_a$;\nno damping in the bearings",
        ha="left",
        va="center",
        **TEXT,
    )
    bearing_detail(ax, (9.7, 6.35))

    # rotation (positive about +Z: the near side moves towards +X), imbalance, gravity
    t = np.radians(np.linspace(196.0, 342.0, 80))
    ax.plot(6.0 * np.cos(t), 1.95 + 0.45 * np.sin(t), color="#08519c", lw=1.6, zorder=5)
    arrow(
        ax,
        (6.0 * np.cos(t[-2]), 1.95 + 0.45 * np.sin(t[-2])),
        (6.0 * np.cos(np.radians(346.0)), 1.95 + 0.45 * np.sin(np.radians(346.0))),
        scale=16,
        color="#08519c",
        zorder=5,
    )
    ax.text(-6.3, 1.75, r"$\Omega$", ha="right", va="center", fontsize=14, color="#08519c")
    ax.add_patch(Circle((5.8, -0.75), 0.13, fc="black"))
    ax.text(5.8, -1.45, r"$U_s, U_d$", ha="center", va="top", fontsize=9)
    arrow(ax, (-9.9, 6.9), (-9.9, 5.5), scale=14, lw=1.2)
    ax.text(-9.7, 6.2, r"$g$ (along $-Z$)", ha="left", va="center", **TEXT)

    # the axes: X to the right, Z up, Y into the page (right-handed)
    ox, oz = -9.4, -7.0
    arrow(ax, (ox, oz), (ox + 1.4, oz))
    arrow(ax, (ox, oz), (ox, oz + 1.4))
    ax.text(ox + 1.7, oz, "X", ha="center", va="center", fontsize=11)
    ax.text(ox, oz + 1.7, "Z", ha="center", va="center", fontsize=11)
    ax.add_patch(Circle((ox, oz), 0.2, fc="white", ec="black", lw=1.0, zorder=3))
    for sign in (1, -1):
        ax.plot([ox - 0.14, ox + 0.14], [oz - sign * 0.14, oz + sign * 0.14], color="black", lw=1.0, zorder=4)
    ax.text(ox, oz - 0.4, "Y (into the page)", ha="center", va="top", fontsize=9)

    # the key
    ax.text(
        -10.8,
        -9.7,
        "Springs of $K_1$ (Eqs. 34, 37-39), each with a damper $\\varsigma k$ in parallel ($C_1 = \\varsigma K_1$); the X springs are drawn,\n"
        "the Y springs ($k_{y1}, k_{y2}, k_{fy}$) lie behind them. The spindle's supports act in the bearing planes ($\\bullet$):\n"
        "$k_{x1}, k_{y1}, k_{sz}$ at $z = -l_1$ to the bracket, $k_{x2}, k_{y2}$ at $z = +l_2$ to the housing. $k_{sxz}$ ($k_{syz}$) couple $w_s$\n"
        "with $u_s$ ($v_s$): off-diagonal terms of $K_1$ without a spring of their own. Flywheel and spindle: origin O, the flywheel centre.",
        ha="left",
        va="top",
        fontsize=9,
        color="#111111",
    )
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(output, dpi=120, bbox_inches="tight")
    return output


if __name__ == "__main__":
    print(f"wrote {draw(Path(sys.argv[1]) if len(sys.argv) > 1 else OUTPUT)}")
