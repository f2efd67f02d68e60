"""Force profile (Fig. 4): the shape forces on a line across the middle of a straight edge.

Normal components of F_a (eqs. 8, 45), acting outside only, and F_r (eq. 9 and our "field"
variant), acting inside only, on a line across the bottom edge of the convergence square
(its radius, parameters and contour sampling). Eq. 9's inward push vanishes at the contour --
the cause of the chatter in Fig. 6 -- while the field variant's tends to pi k_r L.

    result = run(Settings.for_mode(quick=True))
    figures(result, "out/")       # force_profile.png
    notes(result)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from baselines.experiments.common import Settings, figure, save
from swarm_env import forces, geometry
from swarm_env.scenarios import default_num_contour_points, make_scenario
from swarm_env.shapes import make_shape

CASE = "profile"
SCENARIO = "convergence"  # the square, radius, parameters and robot of this scenario
REACH_M = 20.0  # the line runs from REACH_M inside to REACH_M outside
OFFSET_M = 0.013  # keeps the line off the contour samples and off the contour itself
SERIES = {  # name -> (force, variant)
    "F_a, eq. 8 (basic)": ("attraction", "basic"),
    "F_a, eq. 45 (modified)": ("attraction", "modified"),
    "F_r, eq. 9 (paper)": ("repulsion", "paper"),
    "F_r, field (ours)": ("repulsion", "field"),
}
QUOTED = {  # number name -> (series, signed distance in m; < 0 inside)
    "F_a_eq8_at_plus_1m": ("F_a, eq. 8 (basic)", 1.0),
    "F_a_eq45_at_plus_1m": ("F_a, eq. 45 (modified)", 1.0),
    "F_a_eq8_at_plus_20m": ("F_a, eq. 8 (basic)", 20.0),
    "F_a_eq45_at_plus_20m": ("F_a, eq. 45 (modified)", 20.0),
    "F_r_eq9_at_minus_0.5m": ("F_r, eq. 9 (paper)", -0.5),
    "F_r_eq9_at_minus_5m": ("F_r, eq. 9 (paper)", -5.0),
    "F_r_field_at_minus_0.5m": ("F_r, field (ours)", -0.5),
    "F_r_field_at_minus_5m": ("F_r, field (ours)", -5.0),
}


def edge_normal_components(params: forces.ForceParams, radius: float, s: np.ndarray) -> dict[str, np.ndarray]:
    """The inward normal component (N) of each of ``SERIES`` at signed distances ``s`` (m, < 0
    inside) across the middle of the bottom edge of a square of circumradius ``radius``; NaN
    where the force does not act (F_a inside, F_r outside)."""
    square = make_shape("square", radius)
    points, weights = geometry.sample_contour(square, default_num_contour_points([square]))
    half = radius / math.sqrt(2.0)
    inward = np.array([0.0, 1.0])  # the bottom edge y = -half; +y points inside
    s = np.asarray(s, dtype=np.float64)
    pos = np.stack([np.full_like(s, 0.1), -half - s], axis=-1)[None]  # (1, P, 2)
    inside = geometry.points_in_polygon(pos, square)
    out = {}
    for name, (force, variant) in SERIES.items():
        fn = forces.shape_attraction if force == "attraction" else forces.shape_repulsion
        f = fn(pos, points, weights, inside, params, variant)
        acts = inside if force == "repulsion" else ~inside
        out[name] = np.where(acts[0], f[0] @ inward, np.nan)
    return out


def bessel_k0(x: np.ndarray) -> np.ndarray:
    """Modified Bessel function K_0(x) = INT_0^inf exp(-x cosh u) du, by quadrature (x > 0)."""
    x = np.asarray(x, dtype=np.float64)
    u = np.linspace(0.0, 12.0, 4001)
    with np.errstate(over="ignore", invalid="ignore"):
        vals = np.exp(-np.multiply.outer(np.where(np.isfinite(x) & (x > 0), x, np.nan), np.cosh(u)))
    return np.sum(0.5 * (vals[..., 1:] + vals[..., :-1]) * np.diff(u), axis=-1)  # trapezoidal rule


def run(settings: Settings) -> dict:
    """The profiles, eq. 9's infinite-edge formula and the quoted numbers."""
    sc = make_scenario(SCENARIO)
    params = sc.params
    s = np.linspace(-REACH_M, REACH_M, 801) + OFFSET_M
    normal = edge_normal_components(params, sc.radius, s)
    L = 1.0 / params.beta_r
    # An infinite straight edge: eq. 9 gives 2 k_r delta K_0(beta_r delta) at depth delta (-> 0);
    # the field variant tends to pi k_r L at the contour.
    depth = np.where(s < 0, -s, np.nan)
    edge_eq9 = 2 * params.k_r * depth * bessel_k0(params.beta_r * depth)
    numbers = {
        key: float(np.interp(d, s, np.nan_to_num(normal[name], nan=0.0))) for key, (name, d) in QUOTED.items()
    }
    numbers["pi_k_r_L"] = math.pi * params.k_r * L
    numbers["actuator_limit_N"] = sc.robot.max_force
    numbers["radius_m"] = sc.radius
    numbers["sample_spacing_m"] = float(
        geometry.perimeter(make_shape("square", sc.radius))
    ) / default_num_contour_points([make_shape("square", sc.radius)])
    return {
        "case": CASE,
        "settings": settings,
        "rows": [],
        "profile": numbers,
        "curves": {"s": s, "normal": normal, "edge_eq9": edge_eq9},
    }


def figures(result: dict, out: Path) -> list[str]:
    """Fig. 4: the four normal components, eq. 9's infinite-edge formula and the limits."""
    settings: Settings = result["settings"]
    c, p = result["curves"], result["profile"]
    s, limit, edge = c["s"], p["actuator_limit_N"], p["pi_k_r_L"]
    fig = figure((9.0, 4.0), settings.dpi)
    axes = fig.subplots(1, 2)
    zoom = 5.0
    for ax, (lo, hi), title in (
        (axes[0], (-REACH_M, REACH_M), f"across the edge, -{REACH_M:g} m to +{REACH_M:g} m"),
        (axes[1], (-zoom, zoom), "near the contour (zoom)"),
    ):
        for name, values in c["normal"].items():
            ax.plot(s, values, lw=1.3, label=name, ls="--" if "45" in name else "-")
        ax.plot(
            s,
            c["edge_eq9"],
            color="k",
            lw=1.0,
            ls=":",
            zorder=5,
            label="eq. 9, infinite edge: 2 k_r d K0(beta_r d)",
        )
        ax.axhline(limit, color="tab:red", lw=0.7, ls="-.", label=f"actuator limit m a_max = {limit:.0f} N")
        ax.axhline(edge, color="0.5", lw=0.7, ls=":", label="pi k_r L (field, edge limit)")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.axvspan(lo, 0.0, color="tab:blue", alpha=0.06, lw=0)
        ax.set_xlim(lo, hi)
        ax.set_xlabel("signed distance to the contour (m), < 0 inside", fontsize="small")
        ax.set_title(title, fontsize="small")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[0].set_ylabel("inward normal component (N)", fontsize="small")
    axes[1].set_ylim(-zoom, 1.3 * max(limit, edge))
    axes[0].legend(fontsize="x-small", loc="upper left")
    fig.suptitle(
        f"Fig. 4 -- forces across the middle of a straight edge (square, R = {p['radius_m']:g} m); "
        "F_a acts outside only, F_r inside only",
        fontsize="small",
    )
    return [save(fig, out, "force_profile.png")]


def notes(result: dict) -> list[str]:
    """The quoted values of the profile, with the limits they are compared with."""
    p = result["profile"]
    vanishes = p["F_r_eq9_at_minus_0.5m"] < p["F_r_eq9_at_minus_5m"]
    return [
        "**Force profile (Fig. 4).** 0.5 m inside the edge eq. 9's inward push is "
        f"{p['F_r_eq9_at_minus_0.5m']:.1f} N (5 m in: {p['F_r_eq9_at_minus_5m']:.1f} N)"
        + (
            " and it tends to 0 at the contour, matching the infinite-edge formula 2 k_r d K0(beta_r d)"
            if vanishes
            else ""
        )
        + f"; the field variant's is {p['F_r_field_at_minus_0.5m']:.1f} N (tending to pi k_r L = "
        f"{p['pi_k_r_L']:.1f} N at a straight edge; it drops within one sample spacing, "
        f"{p['sample_spacing_m']:.2f} m, of the contour, where max(d, h) caps it). 1 m outside F_a is "
        f"{p['F_a_eq8_at_plus_1m']:.0f} N (eq. 8) and {p['F_a_eq45_at_plus_1m']:.0f} N (eq. 45), "
        + (
            "both far above"
            if min(p["F_a_eq8_at_plus_1m"], p["F_a_eq45_at_plus_1m"]) > p["actuator_limit_N"]
            else "against"
        )
        + f" m a_max = {p['actuator_limit_N']:.0f} N."
    ]
