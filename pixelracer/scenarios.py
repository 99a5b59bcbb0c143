"""The paper's scenarios: a track, a car, a tyre compound and a visual condition.

The table 'Scenarios' of the paper: monza = Ferrari 330 P4 on racing soft, day and clear;
tokyo = NISMO 400R on sport soft, night; spa = Alfa Romeo 4C on sport medium, day and cloudy.
Any other combination of shipped names makes a valid scenario too.
"""
from __future__ import annotations

from dataclasses import dataclass

from .sim.errors import UnknownNameError


@dataclass(frozen=True)
class Scenario:
    """What a race is run on. All four are names of shipped data (see `pixelracer info`)."""

    track: str
    car: str
    tyre: str
    condition: str


SCENARIOS: dict[str, Scenario] = {
    "monza": Scenario("monza", "ferrari_330_p4", "racing_soft", "day_clear"),
    "tokyo": Scenario("tokyo", "nismo_400r", "sport_soft", "night_clear"),
    "spa": Scenario("spa", "alfa_romeo_4c", "sport_medium", "day_cloudy"),
}


def get_scenario(name: str) -> Scenario:
    """The named scenario; a clear error lists the allowed names."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise UnknownNameError("scenario", name, list(SCENARIOS)) from None
