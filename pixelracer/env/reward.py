"""The paper's reward, r = r_p + 10 r_o + 10 r_w + 3 r_s + 5 r_h, as small pure functions (and
one term of ours, r_t for tyres off the track, weight 0 unless chosen).

Each component works on arrays (one value per car) so the single and the vector env share them.
Steering angles are the road-wheel angles in radians.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RewardConfig:
    """Weights and steering-history parameters (the paper's appendix table)."""

    w_progress: float = 1.0
    w_off_course: float = 10.0
    w_wall: float = 10.0
    w_steer_change: float = 3.0
    w_steer_history: float = 5.0
    c_d: float = 0.014        # threshold angle (rad)
    c_s: float = 182.883569   # sensitivity
    c_o: float = 0.034        # offset (rad)
    wall_margin_m: float = 0.0
    """> 0: the wall penalty also counts the control steps that end with the body closer than this to a
    wall (a safety band; not in the paper, which penalises contact only: 0)"""
    w_tyres_off: float = 0.0
    """weight of r_t, the price of tyres beyond the curbs at a step's end (not in the paper: 0)"""
    edge_margin_m: float = 0.0
    """> 0: r_t also counts the tyres closer than this to the outer edge of the curbs (a safety band at
    the track limits, as wall_margin_m is at the walls; 0: the tyres beyond them only)"""
    edge_price: str = "flat"
    """how r_t prices the band of edge_margin_m: 'flat', a tyre in the band costs what a tyre off costs
    (k = max(tyres off, tyres in the band or off)); 'rising', a tyre in the band costs one unit and a tyre
    off two (k = tyres off + tyres in the band or off), so the price still rises from the band to the limit"""


def progress_reward(progress_delta: np.ndarray) -> np.ndarray:
    """r_p: metres of centre-line progress since the last step."""
    return np.asarray(progress_delta, dtype=np.float64)


def off_course_penalty(off_time_delta: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """r_o = -(s_o,t - s_o,t-1) |v|, s_o the total time with at least three tyres off the track."""
    return -np.asarray(off_time_delta) * np.abs(speed)


def tyres_off_penalty(tyres_off: np.ndarray, speed: np.ndarray, step_s: float) -> np.ndarray:
    """r_t = -dt |v| k / 4, k the tyres beyond the curbs at the step's end (0-4), dt the step (s).

    Ours, not the paper's: r_o only counts three tyres or more, so a car may run two wheels on the
    grass for free in the reward (the lap stays valid) while the grass's drag costs it speed; this
    term prices every tyre off at once, where the drag's cost only shows in later progress."""
    return -float(step_s) * np.abs(np.asarray(speed, dtype=np.float64)) * np.asarray(tyres_off, dtype=np.float64) / 4.0


EDGE_PRICES = ("flat", "rising")


def priced_tyre_count(tyres_off: np.ndarray, tyres_near_edge: np.ndarray, edge_price: str) -> np.ndarray:
    """k of r_t under an edge margin: `tyres_near_edge` counts the tyres within the band or beyond the
    limit, `tyres_off` those beyond it (see RewardConfig.edge_price)."""
    off, near = np.asarray(tyres_off, dtype=np.float64), np.asarray(tyres_near_edge, dtype=np.float64)
    if edge_price == "flat":
        return np.maximum(off, near)
    if edge_price == "rising":
        return off + near
    raise ValueError(f"edge_price must be one of {EDGE_PRICES}, got {edge_price!r}")


def wall_time_with_margin(contact_time_delta: np.ndarray, near_wall: np.ndarray, step_s: float) -> np.ndarray:
    """The wall time of a step under `wall_margin_m`: the contact time, or the whole step when the
    step ended with the body inside the margin (whichever is longer)."""
    return np.maximum(np.asarray(contact_time_delta, dtype=np.float64), np.where(near_wall, step_s, 0.0))


def wall_penalty(wall_time_delta: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """r_w = -(s_w,t - s_w,t-1) |v|, s_w the total time in contact with a wall."""
    return -np.asarray(wall_time_delta) * np.abs(speed)


def steer_change_penalty(theta_t: np.ndarray, theta_prev: np.ndarray) -> np.ndarray:
    """r_s = -|theta_t - theta_t-1| (rad)."""
    return -np.abs(np.asarray(theta_t) - np.asarray(theta_prev))


def steer_history_penalty(theta_t, theta_prev, theta_prev2, cfg: RewardConfig = RewardConfig()) -> np.ndarray:
    """r_h = -m_t / (1 + exp(-c_s (Delta_t - c_o))).

    delta_t = theta_t - theta_t-1, Delta_t = |delta_t| + |delta_t-1|, and m_t = 1 only when both
    changes exceed c_d in size and have opposite signs (a zig-zag); 0 otherwise. The paper writes
    'delta > c_d'; with opposite signs one of the two is negative, so the threshold must be on
    magnitudes, which is how it is read here.
    """
    d_t = np.asarray(theta_t) - np.asarray(theta_prev)
    d_p = np.asarray(theta_prev) - np.asarray(theta_prev2)
    mask = (np.abs(d_t) > cfg.c_d) & (np.abs(d_p) > cfg.c_d) & (np.sign(d_t) != np.sign(d_p))
    big_delta = np.abs(d_t) + np.abs(d_p)
    return -mask.astype(np.float64) * (1.0 / (1.0 + np.exp(-cfg.c_s * (big_delta - cfg.c_o))))


def total_reward(components: dict[str, np.ndarray], cfg: RewardConfig = RewardConfig()) -> np.ndarray:
    """The weighted sum of the components produced by `reward_components`."""
    return (cfg.w_progress * components["progress"] + cfg.w_off_course * components["off_course"]
            + cfg.w_wall * components["wall"] + cfg.w_steer_change * components["steer_change"]
            + cfg.w_steer_history * components["steer_history"]
            + cfg.w_tyres_off * components.get("tyres_off", 0.0))


def reward_components(progress_delta, off_time_delta, wall_time_delta, speed, theta_t, theta_prev, theta_prev2,
                      cfg: RewardConfig = RewardConfig(), tyres_off=None, step_s: float = 0.1) -> dict[str, np.ndarray]:
    """All unweighted components, by name: the paper's five and r_t ('tyres_off'; zeros when the
    tyre counts `tyres_off` are not given)."""
    tyres = np.zeros_like(np.asarray(speed, dtype=np.float64)) if tyres_off is None else tyres_off
    return {
        "progress": progress_reward(progress_delta),
        "off_course": off_course_penalty(off_time_delta, speed),
        "wall": wall_penalty(wall_time_delta, speed),
        "steer_change": steer_change_penalty(theta_t, theta_prev),
        "steer_history": steer_history_penalty(theta_t, theta_prev, theta_prev2, cfg),
        "tyres_off": tyres_off_penalty(tyres, speed, step_s),
    }
