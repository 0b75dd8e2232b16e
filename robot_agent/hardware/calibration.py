"""Proximity calibration: raw IR values to metres, per robot, from a TOML file.

The file (``docs/hardware.md`` shows how to write one)::

    model = "epuck"                       # a name of robot_agent.hardware.models
    points = [[0.0, 4095], [0.005, 2133], ...]   # [distance m, raw], raw falling
    trusted = [0.005, 0.05]               # m: the band readings are believed in
    noise_raw = 3.0                       # std of a still reading, raw units
    floor_raw = 40                        # raw with nothing in range
    # optional, per sensor when a robot's ring differs from the model's:
    # sensor_angles_deg = [-17, -46, -90, -151, 151, 90, 46, 17]

Distances are from the sensor, on the robot's surface: the same as the range
ring of :class:`~robot_agent.interfaces.SensePacket`. The controllers'
:class:`~robot_agent.interfaces.RobotParams` sensing figures come from here
too (:meth:`Calibration.robot_params`), so a controller gets the real ring.
"""

from __future__ import annotations

import bisect
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from robot_agent.hardware.models import MODELS, RobotModel
from robot_agent.interfaces import RobotParams

DEFAULT_FILE = Path(__file__).parent / "calibration" / "epuck-default.toml"


class CalibrationError(ValueError):
    """A calibration file that cannot be used; the message says what to fix."""


@dataclass(frozen=True, slots=True)
class Calibration:
    model: RobotModel
    distances: tuple[float, ...]
    """Table distances, m, increasing."""
    raws: tuple[float, ...]
    """Raw value at each distance, strictly decreasing."""
    trusted: tuple[float, float]
    """(near, far) m."""
    noise_raw: float
    floor_raw: int
    sensor_angles_deg: tuple[float, ...]

    def raw_at(self, distance: float) -> float:
        """The curve's raw value at ``distance`` m (linear between points)."""
        d, r = self.distances, self.raws
        if distance <= d[0]:
            return r[0]
        if distance >= d[-1]:
            return r[-1]
        j = bisect.bisect_right(d, distance)
        f = (distance - d[j - 1]) / (d[j] - d[j - 1])
        return r[j - 1] + f * (r[j] - r[j - 1])

    def distance(self, raw: float) -> float | None:
        """Metres for a raw value, or None for "nothing seen" (below the band)."""
        near, far = self.trusted
        if raw < self.raw_at(far):
            return None
        if raw >= self.raw_at(near):
            return near
        # raws decrease with distance: search the reversed table
        r = self.raws
        for j in range(1, len(r)):
            if raw >= r[j]:
                f = (r[j - 1] - raw) / (r[j - 1] - r[j])
                return self.distances[j - 1] + f * (self.distances[j] - self.distances[j - 1])
        return None  # unreachable: raw >= raw_at(far) >= r[-1]

    def ranges(self, raws: tuple[int, ...] | list[int]) -> tuple[float, ...]:
        """A range ring (m, capped at the far end of the band) from raw values."""
        far = self.trusted[1]
        out = []
        for raw in raws:
            d = self.distance(raw)
            out.append(far if d is None else min(d, far))
        return tuple(out)

    @property
    def range_noise(self) -> float:
        """The noise figure in metres at the far end of the band, where it matters
        most (a reading there decides seen or not): raw noise over the slope."""
        far = self.trusted[1]
        slope = (self.raw_at(far - 0.005) - self.raw_at(far)) / 0.005
        return self.noise_raw / slope if slope > 0 else 0.0

    def robot_params(self, base: RobotParams) -> RobotParams:
        """``base`` with this robot's ring: sensor directions, range, noise figure."""
        import math

        return replace(
            base,
            sensor_angles=tuple(math.radians(a) for a in self.sensor_angles_deg),
            sensing_range=self.trusted[1],
            range_noise=self.range_noise,
        )


def load_calibration(path: str | Path | None = None, model: str | None = None) -> Calibration:
    """Read a calibration file (default: the published e-puck curve)."""
    p = Path(path) if path else DEFAULT_FILE
    try:
        data = tomllib.loads(p.read_text())
    except OSError as exc:
        raise CalibrationError(f"{p}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{p}: {exc}") from None
    return parse_calibration(data, str(p), model)


def parse_calibration(data: dict[str, object], where: str = "calibration",
                      model: str | None = None) -> Calibration:
    name = model or str(data.get("model", "epuck"))
    if name not in MODELS:
        raise CalibrationError(f"{where}: model {name!r} is not one of {sorted(MODELS)}")
    m = MODELS[name]
    try:
        pts = sorted((float(d), float(r)) for d, r in data["points"])  # type: ignore[attr-defined]
        near, far = (float(x) for x in data["trusted"])  # type: ignore[attr-defined]
        noise = float(data.get("noise_raw", 0.0))  # type: ignore[arg-type]
        floor = int(data.get("floor_raw", 0))  # type: ignore[call-overload]
        angles = tuple(float(a) for a in data.get("sensor_angles_deg",  # type: ignore[attr-defined]
                                                  m.sensor_angles_deg))
    except (KeyError, TypeError, ValueError) as exc:
        raise CalibrationError(f"{where}: needs points = [[m, raw], ...] and trusted = "
                               f"[near, far] ({type(exc).__name__}: {exc})") from None
    if len(pts) < 2:
        raise CalibrationError(f"{where}: points needs at least two [distance, raw] pairs")
    d = tuple(p[0] for p in pts)
    r = tuple(p[1] for p in pts)
    if any(b >= a for a, b in zip(r, r[1:], strict=False)) or len(set(d)) != len(d):
        raise CalibrationError(f"{where}: raw values must fall strictly as distance grows")
    if not d[0] <= near < far <= d[-1]:
        raise CalibrationError(f"{where}: trusted = [{near}, {far}] must lie inside the "
                               f"table's {d[0]}..{d[-1]} m")
    if len(angles) != len(m.sensor_angles_deg):
        raise CalibrationError(f"{where}: sensor_angles_deg needs "
                               f"{len(m.sensor_angles_deg)} values")
    return Calibration(m, d, r, (near, far), noise, floor, angles)
