"""Optional dependencies: import one, or say which extra installs it.

The core (``swarm_env``, ``baselines``) needs only numpy, gymnasium and pettingzoo. Figures,
frames and GIF animations need the ``viz`` extra (matplotlib, imageio, pillow, pygame); MP4
animations the ``video`` extra (viz + imageio-ffmpeg, which bundles an ffmpeg binary); training
and loading trained policies the ``rl`` extra (torch, Stable-Baselines3, tensorboard).

    from swarm_env.extras import require
    imageio = require("imageio.v2", "viz", "swarm-env render")
    # without imageio: MissingExtraError: swarm-env render needs imageio (the 'viz' extra):
    #   pip install "swarm-formation-env[viz]"  (in a source checkout: pip install -e ".[viz]")
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingExtraError", "require", "install_hint", "EXTRAS"]

DISTRIBUTION = "swarm-formation-env"

# what each extra provides (pyproject.toml's [project.optional-dependencies])
EXTRAS = {
    "viz": "figures, frames and GIF animations (matplotlib, imageio, pillow, pygame)",
    "video": "MP4 animations (the viz extra and imageio-ffmpeg, about 165 MB)",
    "rl": "training and trained policies (torch, stable-baselines3, tensorboard)",
    "bench": "FormationBench statistics (rliable, pandas < 3)",
    "ray": "distributed training on Ray RLlib (ray[rllib]; with the rl extra's torch)",
    "torchrl": "MAPPO / IPPO training on TorchRL (torchrl, tensordict; with the rl extra's torch)",
    "dev": "the test suite (pytest, hypothesis, ruff)",
}


# import name -> the distribution pip installs it from, for the message
_DISTRIBUTIONS = {
    "PIL": "pillow",
    "imageio_ffmpeg": "imageio-ffmpeg",
    "stable_baselines3": "stable-baselines3",
    "sb3_contrib": "sb3-contrib",
    "ray": "ray[rllib]",
}


class MissingExtraError(ModuleNotFoundError):
    """An optional dependency is missing; the message names the extra that installs it."""


def install_hint(extra: str) -> str:
    """The install command for ``extra``, in the PyPI and the source-checkout spelling."""
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}; extras: {sorted(EXTRAS)}")
    return f'pip install "{DISTRIBUTION}[{extra}]"  (in a source checkout: pip install -e ".[{extra}]")'


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module``, or raise ``MissingExtraError`` saying that ``what`` needs ``extra``.

    Args:
        module: the dotted module name, e.g. "imageio.v2".
        extra: the extra that installs it ("viz", "rl", ...).
        what: who needs it, for the message, e.g. "swarm-env render".
    """
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as err:
        top = (err.name or module).split(".")[0]
        dist = _DISTRIBUTIONS.get(top, top)
        raise MissingExtraError(
            f"{what} needs {dist} (the {extra!r} extra): {install_hint(extra)}", name=err.name
        ) from err
