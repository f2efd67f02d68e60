"""The paper's experiments (docs/model.md section 8), one module per case.

| case        | module          | paper      | runs                                                     |
|-------------|-----------------|------------|----------------------------------------------------------|
| convergence | convergence     | Fig. 6     | 4 shapes x 3 variants ("basic", "modified", "field")     |
| transition  | transition      | Fig. 7     | static and moving target, triangle -> pentagon -> square |
| obstacles   | obstacles       | Figs. 3, 8 | layouts "wall", "field" x eq. 40 / eq. 41                |
| moving      | moving          | Fig. 9a    | square moving and turning, two starts                    |
| channel     | channel         | Fig. 9b-d  | square / triangle, with / without the contour controller |
| profile     | force_profile   | Fig. 4     | forces on a line across a straight edge                  |

Each module reads top to bottom and has the same three functions:

- ``run(settings) -> result``: simulate (``common.simulate``: the paper's controller through
  the environment) and measure; ``result["rows"]`` are rows of the results table;
- ``figures(result, out) -> [file names]``: the paper-style figures, headless;
- ``notes(result) -> [paragraphs]``: the paper's claim against the measured numbers, the
  verdict computed against the module's named thresholds, every number formatted from the
  result or the scenario's parameters.

A module may add ``split(settings) -> [settings]`` and ``merge(results) -> result`` to run in
parallel pieces (``baselines.reproduce`` uses them).
"""

from __future__ import annotations

from baselines.experiments import channel, convergence, force_profile, moving, obstacles, transition
from baselines.experiments.common import Settings

__all__ = ["EXPERIMENTS", "Settings"]

EXPERIMENTS = {
    "convergence": convergence,
    "transition": transition,
    "obstacles": obstacles,
    "moving": moving,
    "channel": channel,
    "profile": force_profile,
}
