"""Moved to ``agents.runs.files`` (this name stays for existing imports)."""

from __future__ import annotations

from agents.runs.files import *  # noqa: F403
from agents.runs.files import __all__  # noqa: F401
