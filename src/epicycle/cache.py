"""Where epicycle keeps what it computes once and reuses: ``$EPICYCLE_CACHE`` or
``~/.cache/epicycle`` (diagnosis calibrations, stability maps, carrier finite-element tables)."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_dir"]


def cache_dir() -> Path:
    """``$EPICYCLE_CACHE`` or ``~/.cache/epicycle``."""
    return Path(os.environ.get("EPICYCLE_CACHE", Path.home() / ".cache" / "epicycle"))
