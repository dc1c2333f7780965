from typing import TypedDict

__version__: str

class CapsimoError(Exception):
    """Base class of every capsimo error."""

class CycleError(CapsimoError):
    """A driving cycle name or file is invalid."""

class CycleSummary(TypedDict):
    name: str
    samples: int
    duration_s: float
    distance_km: float
    max_speed_kmh: float
    description: str

def cycles() -> list[CycleSummary]:
    """Summaries of the shipped driving cycles."""

def load_cycle(name_or_path: str, h: float | None = None) -> tuple[list[float], list[float], list[float]]:
    """A cycle (shipped name or CSV path), optionally resampled at step ``h`` s:
    ``(time_s, speed_mps, grade)``."""
