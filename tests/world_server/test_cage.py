"""The observer's largest ring gap (world_server.cage), on positions built by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world_server.cage import GapLog, largest_gaps

OBJ = np.array([[1.0, 1.0]])
R_OBJ = np.array([0.12])


def ring(angles_deg: list[float], radius: float = 0.25) -> np.ndarray:
    return np.array([[1.0 + radius * math.cos(math.radians(a)),
                      1.0 + radius * math.sin(math.radians(a))] for a in angles_deg])


def test_the_largest_gap_of_the_robots_round_an_object() -> None:
    assert largest_gaps(ring([0, 90, 180, 270]), OBJ, R_OBJ, 0.1) == [pytest.approx(math.pi / 2)]
    assert largest_gaps(ring([0, 90, 180]), OBJ, R_OBJ, 0.1) == [pytest.approx(math.pi)]
    # robots beyond r_o + 3 r (0.42 m) are not round it
    far = np.vstack((ring([0, 90]), ring([180, 270], radius=0.6)))
    assert largest_gaps(far, OBJ, R_OBJ, 0.1) == [pytest.approx(1.5 * math.pi)]
    assert largest_gaps(ring([0]), OBJ, R_OBJ, 0.1) == [pytest.approx(2 * math.pi)]


def test_the_log_says_when_an_object_left_the_formation() -> None:
    log = GapLog(("O1",), R_OBJ, 0.1, dt=0.5)
    log.update(0, 0.0, ring([0, 90, 180, 270]), OBJ)
    log.update(1, 0.5, ring([0, 90, 180, 270]), OBJ)
    log.update(2, 1.0, ring([0, 45, 90]), OBJ)
    out = log.summary(series=True)["O1"]
    assert out["left_formation_s"] == 1.0 and out["max_at_s"] == 1.0
    assert out["max_deg"] == pytest.approx(270.0)
    assert out["series_deg"] == [90.0, 270.0]  # every 1 s: ticks 0 and 2
