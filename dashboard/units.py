"""Speed units: chosen once (``--units`` / ``COURTSIDE_UNITS``, the sidebar) and used by every table, chart
and threshold of the dashboard; the overlay takes the same names (``?units=kmh|mps``).

Every number is computed in m/s; only what is shown is converted.
"""

from __future__ import annotations

from dataclasses import dataclass

from perception.errors import ConfigError

__all__ = ["Units", "UNITS", "units_named"]


@dataclass(frozen=True)
class Units:
    """A speed unit: ``label`` as shown, ``factor`` from m/s, ``key`` as in URLs and options."""

    key: str  # "kmh" | "mps"
    label: str  # "km/h" | "m/s"
    factor: float  # shown value = m/s x factor

    def show(self, mps: float) -> float:
        """A speed in m/s as shown in this unit."""
        return float(mps) * self.factor

    def to_mps(self, value: float) -> float:
        """A speed typed in this unit, in m/s."""
        return float(value) / self.factor


UNITS = {"kmh": Units("kmh", "km/h", 3.6), "mps": Units("mps", "m/s", 1.0)}


def units_named(name: str) -> Units:
    """The unit for "kmh" / "km/h" / "mps" / "m/s".

    Raises:
        ConfigError: another name (names ``dashboard.units``).
    """
    key = str(name).strip().lower().replace("/", "").replace("km/h", "kmh")
    key = {"kmh": "kmh", "ms": "mps", "mps": "mps"}.get(key)
    if key is None:
        raise ConfigError("dashboard.units", f"'kmh' or 'mps', got {name!r}")
    return UNITS[key]
