"""Engine tasks that fail, for the engine's tests: importable by its worker processes."""

from __future__ import annotations

import os
from typing import Any


def raises(payload: dict[str, Any]) -> dict[str, Any]:
    """A run whose code raises."""
    raise RuntimeError(f"boom in {payload['source']}")


def dies(payload: dict[str, Any]) -> dict[str, Any]:
    """A run that takes its worker process down with it (as a segfault would)."""
    os._exit(3)


def not_a_row(payload: dict[str, Any]) -> Any:
    """A task that returns something that is not a row."""
    return 42
