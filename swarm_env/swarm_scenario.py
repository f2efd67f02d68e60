"""The ``swarm`` scenario: the convergence case for large N (default 1,000 robots, up to 10,000).

The target's circumradius and the start box grow with sqrt(N) so that the formation holds the
robots at a fixed spacing s whatever N is: the shape's area is N s^2 (about s / 1.07 between
neighbours of a hexagonal packing), the robots start in a square box of the same area per
robot (side s sqrt(N)) centred half a radius plus half the box below the shape's lowest point.

Parameters, and why (the section 5.1 values are kept where they carry over):

| what           | value               | why                                                        |
|----------------|---------------------|------------------------------------------------------------|
| spacing s      | 6 m                 | six body radii: well clear of the 1 m collision distance  |
| beta_m         | 0.5 / m (2 m reach) | beta_m s = 3. Section 5.1's 0.05 reaches 276 m at the 1e-6 |
|                |                     | truncation: every robot would sum over ~4,000 others at    |
|                |                     | this spacing; 0.5 truncates at r_c = 27.6 m (~70 within)   |
| k_m            | 80 N                | the nearest-neighbour push k_m e^(-beta_m s) = 4 N, as in  |
|                |                     | the convergence case (15 e^(-0.05 * 26 m) = 4 N at its 26 m |
|                |                     | spacing). Eq. 47's k_m = N F_per is not used: it scales    |
|                |                     | with all N robots, but only the ~70 within reach push      |
| R_s, beta_a, beta_ac, beta_r, k_a, k_ac, k_r | section 5.1 (10 m, 0.1, 2, 1) | local: they set the force near the contour, which |
|                |                     | does not change with the shape's size                      |
| repulsion      | "field"             | eq. 9's boundary push vanishes at the contour and the edge |
|                |                     | robots ride it (PAPER.md); "field"'s does not              |
| contour samples| K = 1024            | ~1.5 m apart at N = 1,000; the exact K-sum is the step's   |
|                |                     | largest cost (1 m -> 6 m spacing changes F_r under 1%)     |
| horizon        | 300 s               | the convergence case's                                     |

Change ``num_robots`` and the radius and start box follow; an explicit ``radius`` or
``layout`` override is kept as given (then only the other one follows N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm_env import geometry
from swarm_env.controller import Variants
from swarm_env.forces import ForceParams
from swarm_env.scenarios import Layout, Scenario, register
from swarm_env.shapes import make_shape
from swarm_env.validation import check_int, check_number

__all__ = ["SwarmScenario", "swarm_radius", "swarm_layout", "SWARM_SPACING", "SWARM"]

SWARM_SPACING = 6.0
"""s (m): the area per robot of the ``swarm`` scenario's target is s^2."""


def swarm_radius(num_robots: int, spacing: float = SWARM_SPACING, shape: str = "square") -> float:
    """The circumradius R (m) at which ``shape`` has area N s^2: R = s sqrt(N / A_1), A_1 the
    area of the shape at circumradius 1."""
    unit_area = float(geometry.polygon_area(make_shape(shape, 1.0)))
    return spacing * math.sqrt(num_robots / unit_area)


def swarm_layout(num_robots: int, radius: float, spacing: float = SWARM_SPACING) -> Layout:
    """A start box of side s sqrt(N) (area N s^2), its top edge half a radius below the shape."""
    size = spacing * math.sqrt(num_robots)
    return Layout("below", size=size, gap=0.5 * radius + 0.5 * size)


@dataclass(frozen=True)
class SwarmScenario(Scenario):
    """A ``Scenario`` whose radius and layout follow ``num_robots`` and ``shape``
    (``swarm_radius``, ``swarm_layout`` at ``spacing``) unless they were overridden.
    ``derived`` holds the (radius, layout) last derived ((): derive now); a radius or layout
    that differs from it was given by the user and is kept."""

    spacing: float = SWARM_SPACING
    derived: tuple = ()

    def __post_init__(self) -> None:
        # validated before the radius and the layout derive from them (a 400-digit integer or a
        # Fraction is refused here in one line, not an OverflowError inside math.sqrt)
        object.__setattr__(self, "num_robots", check_int("num_robots", self.num_robots))
        object.__setattr__(self, "spacing", check_number("spacing", self.spacing, positive=True))
        auto_radius = not self.derived or self.radius == self.derived[0]
        auto_layout = not self.derived or self.layout == self.derived[1]
        auto_radius &= isinstance(self.shape, str) and not self.schedule
        if auto_radius and isinstance(self.shape, str):
            object.__setattr__(self, "radius", swarm_radius(self.num_robots, self.spacing, self.shape))
        if auto_layout:
            check_number("radius", self.radius, positive=True)  # the layout derives from it
            object.__setattr__(self, "layout", swarm_layout(self.num_robots, self.radius, self.spacing))
        # a value given by the user is never derived again (None matches nothing)
        object.__setattr__(
            self, "derived", (self.radius if auto_radius else None, self.layout if auto_layout else None)
        )
        super().__post_init__()


def _swarm() -> SwarmScenario:
    beta_m, spacing = 0.5, SWARM_SPACING
    k_m = 4.0 * math.exp(beta_m * spacing)  # 4 N from the nearest neighbour: 80.3 N
    return SwarmScenario(
        name="swarm",
        description="Large N: 1,000 robots (any N up to 10,000) converge on a square whose radius and "
        "start box grow with sqrt(N), 6 m apart; short-reach member repulsion (beta_m = 0.5).",
        num_robots=1000,
        shape="square",
        params=ForceParams(beta_m=beta_m, k_m=round(k_m, 1)),
        variants=Variants(repulsion="field"),
        num_contour_points=1024,
        contacts="solid",  # solid robot bodies (swarm_env.contacts), through the cell list
        horizon=300.0,
        spacing=spacing,
    )


SWARM = register(_swarm())
