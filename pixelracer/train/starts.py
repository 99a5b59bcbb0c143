"""Line starts for training: the reference lap's racing line and speed profile as `LineStarts`.

With `EnvConfig.line_start_share` > 0 some of the training env's random resets put the car on a
line at that line's speed (issue 14, item 4: exploration that finds late braking). A policy that
has learned to lift early on the straights never drives at 280-300 km/h into a braking zone, so its
critic never learns that braking from there works; starts on the reference lap's speed profile put
those states into the replay. The reference belongs to a layer above the env, so the trainer builds
the starts here and hands them to the env (`RacingVectorEnv.set_line_starts`).
"""
from __future__ import annotations

import numpy as np

STATION_STEP_M = 5.0


def reference_line_starts(env_cfg, step_m: float = STATION_STEP_M):
    """`LineStarts` along the reference lap (racing line, speed profile) of `env_cfg`'s track, car and tyre."""
    from ..env import LineStarts
    from ..reference.reference import compute_reference, line_heading_offset
    names = env_cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    length = float(ref.track.length)
    s = np.arange(0.0, length, step_m)
    u = ref.u_at(s)
    return LineStarts(s=s, offset=np.asarray(ref.line.offset_at(s), dtype=np.float64),
                      speed=np.asarray(ref.profile.speed_at(u), dtype=np.float64),
                      heading_offset=np.array([line_heading_offset(ref, float(si), float(ui)) for si, ui in zip(s, u)]))


def attach_line_starts(env, env_cfg) -> None:
    """Give `env` the reference lap's line starts when its config asks for them (a no-op otherwise)."""
    if env_cfg.line_start_share > 0:
        env.set_line_starts(reference_line_starts(env_cfg))
