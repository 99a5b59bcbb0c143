"""Environment configuration: one frozen dataclass, validated, with the paper's defaults."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ..scenarios import SCENARIOS, get_scenario
from ..sim.track import Track, track_argument
from .reward import EDGE_PRICES, RewardConfig

TIMING_MODES = ("sync", "realtime")
MIRROR_MODES = ("on", "masked", "off")
IMAGE_SIZES_HINT = "an int from 8 to 1024 (64 is the paper's; 32 for its ablation)"


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a pixelracer task.

    Scenario fields (`track`, `car`, `tyre`, `condition`) default to those of `scenario`; set any
    of them to change one thing (the perturbation study's other car or time of day).

    `track` is a shipped name, the path of a track file (.yaml or racetrack-database .csv; made
    absolute here, so a saved config loads from any working directory, and checked to exist) or a
    `Track` (recorded by its file; one built in memory works in this process but cannot be saved).
    """

    scenario: str | None = "monza"
    track: str | Track | None = None
    car: str | None = None
    tyre: str | None = None
    condition: str | None = None
    # observation
    image: bool = True
    image_size: int = 64
    grayscale: bool = False
    mirror: str = "on"                 # on | masked (black) | off
    include_velocity: bool = True
    include_acceleration: bool = True
    course_horizon_s: float = 5.9      # 59 points at 0.1 s steps; the paper's ablations use 2 and 4
    course_min_speed: float = 10.0     # m/s: the course points' horizon is course_horizon_s at the car's speed,
                                       # never below this one (ours; 10: a car at standstill still sees 59 m).
                                       # A floor above the top speed makes the points fixed distances ahead
                                       # (docs/env.md; measured not to pay on Monza)
    proprio_noise_pct: float = 0.0     # multiplicative Gaussian noise, std in % of each value
    pixel_dropout_pct: float = 0.0     # % of image pixels set to black at random, each step
    # episode
    episode_seconds: float = 150.0
    max_launch_speed_kmh: float = 104.607
    reset_width_margin: float = 0.05   # lateral starts reach 5 % of the track width beyond each limit
    reset_heading_lookahead_m: float = 30.0
    early_termination: bool = False    # end an episode when stuck or driving the wrong way
    # starts on a racing line at its speed (issue 14: states at full speed before the braking points,
    # which a policy that has learned to lift never reaches); the line comes from `set_line_starts`
    line_start_share: float = 0.0      # share of random resets placed on the line (0: the paper's starts only)
    line_start_speed_min: float = 0.85 # speed at a line start: the line's speed times U(this, 1)
    line_start_seconds: float = 20.0   # episode length after a line start (s)
    line_start_braking_share: float = 0.0  # share of line starts drawn in the line's braking zones only
                                       # (the rest uniformly along the lap; 0: uniform, the random stream as before)
    stuck_seconds: float = 5.0
    # timing
    timing: str = "sync"               # sync | realtime
    latency_frames: tuple[int, int] = (2, 4)  # realtime: delay sampled uniformly in frames (60 Hz), inclusive
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self):
        self._check_finite()
        if self.track is not None:
            object.__setattr__(self, "track", track_argument(self.track))
        if self.scenario is not None:
            get_scenario(self.scenario)  # raises with the allowed names
        elif None in (self.track, self.car, self.tyre, self.condition):
            raise ValueError("without a scenario, track, car, tyre and condition must all be given "
                             f"(scenarios: {', '.join(SCENARIOS)})")
        if self.timing not in TIMING_MODES:
            raise ValueError(f"timing must be one of {TIMING_MODES}, got {self.timing!r}")
        if self.mirror not in MIRROR_MODES:
            raise ValueError(f"mirror must be one of {MIRROR_MODES}, got {self.mirror!r}")
        if not isinstance(self.image_size, int) or not 8 <= self.image_size <= 1024:
            raise ValueError(f"image_size must be {IMAGE_SIZES_HINT}, got {self.image_size!r}")
        if not 0.1 <= self.course_horizon_s <= 30.0:
            raise ValueError(f"course_horizon_s must lie in [0.1, 30] s, got {self.course_horizon_s}")
        if not 1.0 <= self.course_min_speed <= 200.0:
            raise ValueError(f"course_min_speed must lie in [1, 200] m/s, got {self.course_min_speed}")
        for name in ("proprio_noise_pct", "pixel_dropout_pct"):
            v = getattr(self, name)
            if not 0.0 <= v <= 100.0:
                raise ValueError(f"{name} must lie in [0, 100], got {v}")
        if not 0.0 <= self.line_start_share <= 1.0:
            raise ValueError(f"line_start_share must lie in [0, 1], got {self.line_start_share}")
        if not 0.0 <= self.line_start_braking_share <= 1.0:
            raise ValueError(f"line_start_braking_share must lie in [0, 1], got {self.line_start_braking_share}")
        if not 0.0 < self.line_start_speed_min <= 1.0:
            raise ValueError(f"line_start_speed_min must lie in (0, 1], got {self.line_start_speed_min}")
        if self.line_start_seconds < 0.1:
            raise ValueError(f"line_start_seconds must be >= 0.1, got {self.line_start_seconds}")
        if self.episode_seconds < 0.1:
            raise ValueError(f"episode_seconds must be >= 0.1, got {self.episode_seconds}")
        if not 0.0 <= self.reward.wall_margin_m <= 2.0:
            raise ValueError(f"reward.wall_margin_m must lie in [0, 2] m, got {self.reward.wall_margin_m}")
        if not 0.0 <= self.reward.edge_margin_m <= 2.0:
            raise ValueError(f"reward.edge_margin_m must lie in [0, 2] m, got {self.reward.edge_margin_m}")
        if self.reward.edge_margin_m > 0.0 and self.reward.w_tyres_off == 0.0:
            raise ValueError("reward.edge_margin_m prices tyres near the track limits in the tyres-off term, whose "
                             "weight reward.w_tyres_off is 0: give w_tyres_off > 0 (pixelracer train --w-tyres-off W)")
        if self.reward.edge_price not in EDGE_PRICES:
            raise ValueError(f"reward.edge_price must be one of {', '.join(EDGE_PRICES)}, got {self.reward.edge_price!r}")
        if self.reward.edge_price != "flat" and self.reward.edge_margin_m == 0.0:
            raise ValueError(f"reward.edge_price {self.reward.edge_price!r} prices the band of reward.edge_margin_m, "
                             "which is 0: give edge_margin_m > 0 (pixelracer train --edge-margin M)")
        if not 0.0 <= self.reward.w_tyres_off <= 100.0:
            raise ValueError(f"reward.w_tyres_off must lie in [0, 100], got {self.reward.w_tyres_off}")
        lo, hi = self.latency_frames
        if not 0 <= lo <= hi <= 6:
            raise ValueError(f"latency_frames must be (lo, hi) with 0 <= lo <= hi <= 6 frames (0.1 s), got {self.latency_frames}")

    def _check_finite(self) -> None:
        """NaN and infinity pass the range checks (every comparison with NaN is False): reject them first."""
        for owner, prefix in ((self, ""), (self.reward, "reward.")):
            for f in dataclasses.fields(owner):
                v = getattr(owner, f.name)
                if isinstance(v, float) and not math.isfinite(v):
                    raise ValueError(f"{prefix}{f.name} must be a finite number, got {v}")

    def resolved(self) -> dict[str, str | Track]:
        """The track, car, tyre and condition this config runs (the track a name, an absolute file
        path or a Track built in memory)."""
        base = get_scenario(self.scenario) if self.scenario else None
        return {k: getattr(self, k) or getattr(base, k) for k in ("track", "car", "tyre", "condition")}

    @property
    def max_steps(self) -> int:
        return int(round(self.episode_seconds * 10))

    def replace(self, **changes) -> "EnvConfig":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """The config as plain data (what runs and checkpoints save as JSON)."""
        if isinstance(self.track, Track):
            raise ValueError(f"track {self.track.name!r} was built in memory and cannot be saved with the config; "
                             "write it to a .yaml file (docs/tracks.md) or load it from its .csv, and give the path")
        return dataclasses.asdict(self)
