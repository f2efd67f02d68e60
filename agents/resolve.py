"""Moved to ``agents.runs.resolve`` (this name stays for existing imports): ``resolve``,
``resolve_env``, ``register_backend``, ``backend_of``, ``run_dir_of``, ``ResolvedPolicy``,
``ScenarioMismatchWarning``."""

from __future__ import annotations

from agents.runs.resolve import *  # noqa: F403
from agents.runs.resolve import __all__  # noqa: F401
