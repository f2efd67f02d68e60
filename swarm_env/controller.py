"""The paper's potential-field controller: u_i = F_a + F_r + F_m + F_o (section 2).

Computed for every robot of every world at once from the world's current contour, obstacles
and positions, by the public functions of ``swarm_env.forces``: eqs. 8/45 run only over the
robots outside the contour and eq. 9 only over those inside, so no robot-sample pair is
evaluated twice.
The world applies the actuator limit (eq. 43) afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm_env import contour_field, forces
from swarm_env.forces import ForceParams
from swarm_env.neighbours import PairView
from swarm_env.validation import check_int
from swarm_env.world import World

__all__ = ["Variants", "potential_field_components", "potential_field_force"]


@dataclass(frozen=True)
class Variants:
    """Which equation each force uses.

    attraction: "basic" (eq. 8) | "modified" (eq. 45); repulsion: "paper" (eq. 9) | "field"
    (ours); obstacle: "basic" (eq. 40) | "escape" (eq. 41).

    And how F_a and F_r are evaluated: contour_forces "exact" (the K-point sums of eqs. 33-34)
    or "grid" (tabulated fields interpolated per robot, exact where the tables cannot meet
    their error bound; ``swarm_env.contour_field``), with ``grid_resolution`` nodes per axis
    of each grid level.
    """

    attraction: Literal["basic", "modified"] = "modified"
    repulsion: Literal["paper", "field"] = "paper"
    obstacle: Literal["basic", "escape"] = "escape"
    contour_forces: str = "exact"
    grid_resolution: int = contour_field.DEFAULT_RESOLUTION

    def __post_init__(self) -> None:
        resolution = check_int(
            "grid_resolution",
            self.grid_resolution,
            minimum=contour_field.MIN_RESOLUTION,
            maximum=contour_field.MAX_RESOLUTION,
        )
        object.__setattr__(self, "grid_resolution", resolution)
        for name, allowed in (
            ("attraction", forces.ATTRACTION_VARIANTS),
            ("repulsion", forces.REPULSION_VARIANTS),
            ("obstacle", forces.OBSTACLE_VARIANTS),
            ("contour_forces", contour_field.CONTOUR_FORCE_MODES),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"unknown {name} variant {value!r}; choose one of {list(allowed)}")


def potential_field_components(
    world: World, params: ForceParams, variants: Variants, pairs: PairView | None = None
) -> dict[str, np.ndarray]:
    """Each force of the controller, (E, N, 2) each: keys "attraction", "repulsion",
    "member", "obstacle". ``pairs``: the step's ``neighbours.PairView`` of the world's
    positions (its path, dense or cells, is the member repulsion's)."""
    pos = world.positions
    points, w, inside = world.contour_points, world.contour_weights, world.inside
    if variants.contour_forces == "grid":
        attraction, repulsion = contour_field.grid_contour_forces(
            world, params, variants.attraction, variants.repulsion, variants.grid_resolution
        )
    else:
        # Each robot is either outside (eq. 8/45) or inside (eq. 9): the two sums run over
        # disjoint sets of robots, so nothing is computed twice.
        attraction = forces.shape_attraction(pos, points, w, inside, params, variants.attraction)
        repulsion = forces.shape_repulsion(pos, points, w, inside, params, variants.repulsion)
    out = {
        "attraction": attraction,
        "repulsion": repulsion,
        "member": forces.member_repulsion(pos, params, diameter=world.config.robot.diameter, pairs=pairs),
    }
    if len(world.obstacle_weights):
        out["obstacle"] = forces.obstacle_repulsion(
            pos, world.obstacle_points, world.obstacle_weights, params, variants.obstacle
        )
    else:
        out["obstacle"] = np.zeros_like(pos)
    return out


def potential_field_force(
    world: World, params: ForceParams, variants: Variants, pairs: PairView | None = None
) -> np.ndarray:
    """u = F_a + F_r + F_m + F_o for every robot, (E, N, 2) newtons, before the actuator limit."""
    c = potential_field_components(world, params, variants, pairs)
    return c["attraction"] + c["repulsion"] + c["member"] + c["obstacle"]
