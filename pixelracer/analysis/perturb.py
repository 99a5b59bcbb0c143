"""The perturbation study: how a policy drives when what it sees or drives is changed at evaluation.

The paper's appendix 'Perturbation Study' (Monza): noise in the on-board values (0-8 %), random
pixel dropout (0-20 % of the pixels black), dropout of the pixels Guided Grad-CAM marks, other times
of day, and four other car models. Here each kind is a set of levels:

- `noise`, a level in %: `ProprioNoise`, each on-board value times (1 + N(0, level/100)), every step;
- `dropout`, % of pixels: `PixelDropout`, each pixel (all channels) black with probability
  level/100, every step;
- `gradcam-dropout`, % of pixels: `GradCamDropout`, the level % of pixels with the highest Guided
  Grad-CAM (either action) black, every step;
- `time-of-day`, a condition: the env renders that condition (`EnvConfig.condition`);
- `cars`, a car: the env simulates that car (`EnvConfig.car`), the paper's 'different cars'.

The three observation perturbations are Gymnasium observation wrappers around the evaluation env
only: the policy sees the perturbed observation, the simulator and the lap timing do not change.
Each wrapper has its own seeded generator and counts what it applied (`applied()`), so a study
reports the noise and the dropout it really used. (`EnvConfig.proprio_noise_pct` and
`pixel_dropout_pct` do the same inside the env, e.g. to train with noise; the study leaves a
checkpoint's own settings as they were and adds the wrapper's perturbation on top.)

Other cars *on track* (traffic) are not supported: the simulator's `World` advances independent
cars that do not collide, and the renderer draws no cars, so another car could never appear in
the ego image. `traffic` is refused with that explanation rather than faked.

Each level drives the flying-lap protocol (`pixelracer.env.flying_lap`: the rolling start 300 m
before the line, `laps` timed laps, a lap time limit) once per checkpoint, and reports the
completion share (laps completed / laps attempted), the course coverage (metres driven before the
run ended / lap length; the run-up counts) and the lap times of the completed laps.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np

KINDS = ("noise", "dropout", "gradcam-dropout", "time-of-day", "cars", "traffic")
PAPER_CARS = ("porsche_959", "peugeot_205_t16_evo2", "dodge_viper_gts", "lamborghini_countach_25th")
"""The paper's four generalisation cars, in ascending order of power."""
DEFAULT_LEVELS: dict[str, tuple[float, ...]] = {"noise": (0.0, 2.0, 4.0, 6.0, 8.0), "dropout": (0.0, 5.0, 10.0, 20.0),
                                                "gradcam-dropout": (0.0, 1.0, 2.0, 5.0)}
NUMERIC_KINDS = tuple(DEFAULT_LEVELS)
IMAGE_KINDS = ("dropout", "gradcam-dropout", "time-of-day")
"""Kinds that change only the image: meaningless for a policy that sees none."""
TRAFFIC_UNSUPPORTED = ("other cars on track are not supported: the simulator's World advances independent cars that "
                       "never collide and the renderer draws no cars, so the ego image cannot show another car. "
                       "--kind cars runs the paper's 'different cars' study (other car models) instead")
DEFAULT_STUCK_S = 10.0


# ---- the wrappers ----

def _core(self):
    """The wrapped RacingEnv's RaceCore (the flying-lap protocol reads `env.core.track`)."""
    return self.env.unwrapped.core


class Perturbation(gym.ObservationWrapper):
    """An observation wrapper with its own seeded generator that counts what it applied."""

    core = property(_core)

    def __init__(self, env: gym.Env, seed: int | None = None):
        super().__init__(env)
        self.rng = np.random.default_rng(seed)
        self.frames = 0

    def applied(self) -> dict[str, Any]:
        """What the wrapper did so far (frames seen and its measured perturbation)."""
        return {"frames": self.frames}


def _check_pct(name: str, pct: float) -> float:
    pct = float(pct)
    if not (math.isfinite(pct) and 0.0 <= pct <= 100.0):
        raise ValueError(f"{name} level must be a percentage in [0, 100], got {pct}")
    return pct


class ProprioNoise(Perturbation):
    """Multiplicative Gaussian noise on the on-board values: each value times (1 + N(0, pct/100)),
    drawn independently for every value and step (the paper's sensor noise, after GT Sophy's)."""

    def __init__(self, env: gym.Env, pct: float, seed: int | None = None):
        super().__init__(env, seed)
        self.sd = _check_pct("noise", pct) / 100.0
        self._n = 0
        self._sum = 0.0
        self._sumsq = 0.0

    def observation(self, obs: dict) -> dict:
        p = np.asarray(obs["proprio"])
        eps = self.rng.normal(0.0, self.sd, p.shape) if self.sd > 0 else np.zeros(p.shape)
        self.frames += 1
        self._n += eps.size
        self._sum += float(eps.sum())
        self._sumsq += float((eps * eps).sum())
        return {**obs, "proprio": (p * (1.0 + eps)).astype(p.dtype)}

    def applied(self) -> dict[str, Any]:
        if self._n == 0:
            return {"frames": 0, "noise_std_pct": None, "noise_mean_pct": None}
        mean = self._sum / self._n
        std = math.sqrt(max(self._sumsq / self._n - mean * mean, 0.0))
        return {"frames": self.frames, "noise_std_pct": 100.0 * std, "noise_mean_pct": 100.0 * mean}


class _Dropout(Perturbation):
    """Blacks out a set of pixels (all channels) each frame; counts the share it blacked out."""

    def __init__(self, env: gym.Env, pct: float, seed: int | None = None):
        super().__init__(env, seed)
        self.pct = _check_pct("dropout", pct)
        self._dropped = 0
        self._pixels = 0

    def mask(self, obs: dict) -> np.ndarray:
        """(H, W) bool: the pixels to black out in this frame."""
        raise NotImplementedError

    def observation(self, obs: dict) -> dict:
        img = np.array(obs["image"])
        drop = self.mask(obs) if self.pct > 0 else np.zeros(img.shape[:2], bool)
        img[drop] = 0
        self.frames += 1
        self._dropped += int(drop.sum())
        self._pixels += drop.size
        return {**obs, "image": img}

    def applied(self) -> dict[str, Any]:
        share = 100.0 * self._dropped / self._pixels if self._pixels else None
        return {"frames": self.frames, "dropped_pct": share}


class PixelDropout(_Dropout):
    """Random pixel dropout: each pixel black with probability pct/100, independently each frame."""

    def mask(self, obs: dict) -> np.ndarray:
        return self.rng.random(np.shape(obs["image"])[:2]) < self.pct / 100.0


class GradCamDropout(_Dropout):
    """The pct % of pixels with the highest Guided Grad-CAM black, recomputed every frame.

    A pixel's value is the larger of its two normalised maps (steering, pedal); only pixels with a
    positive value are ever dropped, so a frame whose maps mark fewer pixels loses fewer (the
    measured share is in `applied()`). explainer: a `GuidedGradCamExplainer` of the driving policy.
    """

    def __init__(self, env: gym.Env, explainer, pct: float, seed: int | None = None):
        super().__init__(env, pct, seed)
        self.explainer = explainer

    def mask(self, obs: dict) -> np.ndarray:
        img = np.asarray(obs["image"])
        others = [np.asarray(obs[k])[None] for k in self.explainer.model.keys[1:]]
        maps, _ = self.explainer.saliency(img[None], others)
        return top_pixels(maps[0].max(axis=0), self.pct)


def top_pixels(values: np.ndarray, pct: float) -> np.ndarray:
    """(H, W) bool: the round(pct % of H * W) pixels with the largest values, positive ones only."""
    flat = values.ravel()
    k = int(round(pct / 100.0 * flat.size))
    order = np.argsort(-flat, kind="stable")[:k]
    out = np.zeros(flat.size, bool)
    out[order[flat[order] > 0]] = True
    return out.reshape(values.shape)


class EndWhenStuck(gym.Wrapper):
    """Truncates the episode when the car gains less than 1 m of progress in `seconds` (a car that
    stopped or lost its way ends its run now rather than at the lap time limit); `stuck` says so."""

    core = property(_core)

    def __init__(self, env: gym.Env, seconds: float = DEFAULT_STUCK_S):
        super().__init__(env)
        if not (math.isfinite(seconds) and seconds > 0):
            raise ValueError(f"stuck seconds must be > 0, got {seconds}")
        self.seconds = float(seconds)
        self.stuck = False
        self._best = 0.0
        self._since = 0.0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.stuck, self._best, self._since = False, float(info["progress"]), 0.0
        return obs, info

    def step(self, action):
        obs, reward, term, trunc, info = self.env.step(action)
        if info["progress"] > self._best + 1.0:
            self._best, self._since = float(info["progress"]), 0.0
        else:
            self._since += 0.1
        if self._since >= self.seconds - 1e-9:
            self.stuck, trunc = True, True
        return obs, reward, term, trunc, info


# ---- levels ----

def parse_levels(kind: str, texts: Sequence[str] | None, trained: dict[str, str]) -> list:
    """The levels of a kind from the command line (None: the defaults), checked.

    Numeric kinds take percentages; `time-of-day` condition names (default: the trained one, then
    every other); `cars` car names (default: the trained car and the paper's four)."""
    check_kind(kind)
    if kind in NUMERIC_KINDS:
        if not texts:
            return list(DEFAULT_LEVELS[kind])
        out = []
        for t in texts:
            try:
                out.append(_check_pct(kind, float(t)))
            except ValueError:
                raise ValueError(f"--kind {kind} takes percentages in [0, 100] as levels, got {t!r}") from None
        return out
    if kind == "time-of-day":
        from ..render import CONDITIONS
        allowed, first = list(CONDITIONS), trained["condition"]
    else:
        from ..sim import car_names
        allowed, first = car_names(), trained["car"]
    if not texts:
        rest = [c for c in (allowed if kind == "time-of-day" else PAPER_CARS) if c != first]
        return [first, *rest]
    bad = [t for t in texts if t not in allowed]
    if bad:
        what = "condition" if kind == "time-of-day" else "car"
        raise ValueError(f"unknown {what} {', '.join(map(repr, bad))}; allowed: {', '.join(allowed)}")
    return list(texts)


def check_kind(kind: str) -> None:
    """ValueError for an unknown kind, and for `traffic` (not supported: see TRAFFIC_UNSUPPORTED)."""
    if kind == "traffic":
        raise ValueError(TRAFFIC_UNSUPPORTED)
    if kind not in KINDS:
        allowed = ", ".join(k for k in KINDS if k != "traffic")
        raise ValueError(f"unknown perturbation kind {kind!r}; allowed: {allowed}")


def level_label(kind: str, level) -> str:
    return f"{level:g} %" if kind in NUMERIC_KINDS else str(level)


Wrap = Callable[[gym.Env], gym.Env]


def level_setup(kind: str, level, env_cfg, explainer=None, seed: int = 0):
    """(EnvConfig, wrap): the env config and the observation wrapper of one level."""
    if kind == "noise":
        return env_cfg, lambda env: ProprioNoise(env, level, seed)
    if kind == "dropout":
        return env_cfg, lambda env: PixelDropout(env, level, seed)
    if kind == "gradcam-dropout":
        if explainer is None:
            raise ValueError("gradcam-dropout needs the policy's Guided Grad-CAM explainer")
        return env_cfg, lambda env: GradCamDropout(env, explainer, level, seed)
    if kind == "time-of-day":
        return env_cfg.replace(condition=level), lambda env: env
    if kind == "cars":
        return env_cfg.replace(car=level), lambda env: env
    check_kind(kind)
    raise AssertionError(kind)


# ---- driving ----

@dataclass
class Run:
    """One flying-lap run of one policy at one level."""

    laps_attempted: int
    lap_times_s: list[float]
    valid: list[bool]
    metres_driven: float
    lap_length_m: float
    attempted_m: float
    stop_reason: str
    applied: dict = field(default_factory=dict)

    @property
    def laps_completed(self) -> int:
        return len(self.lap_times_s)

    @property
    def course_coverage(self) -> float:
        """Metres driven before the run ended, in lap lengths."""
        return self.metres_driven / self.lap_length_m

    def to_dict(self) -> dict:
        return {"laps_attempted": self.laps_attempted, "laps_completed": self.laps_completed,
                "lap_times_s": self.lap_times_s, "valid": self.valid, "metres_driven": round(self.metres_driven, 1),
                "lap_length_m": round(self.lap_length_m, 1), "attempted_m": round(self.attempted_m, 1),
                "course_coverage": round(self.course_coverage, 4), "stop_reason": self.stop_reason,
                "applied": self.applied}


def drive_flying_laps(env_cfg, driver: Callable, wrap: Wrap = lambda env: env, laps: int = 1,
                      max_lap_s: float | None = None, stuck_s: float = DEFAULT_STUCK_S) -> Run:
    """`laps` flying laps of driver(obs) -> action in env_cfg's env wrapped by `wrap` (the protocol of
    `pixelracer.env.flying_lap`, as `pixelracer eval` drives), ending early when stuck for stuck_s."""
    from ..env import RacingEnv
    from ..env.flying_lap import FlyingLapProtocol, flying_lap_config, run_flying_laps
    from ..sim import load_track
    protocol = FlyingLapProtocol(laps=laps, max_lap_s=max_lap_s)
    length = load_track(env_cfg.resolved()["track"]).length
    perturbed = wrap(RacingEnv(flying_lap_config(env_cfg, protocol, length)))
    env = EndWhenStuck(perturbed, stuck_s)
    seen: dict[str, float] = {}

    def on_step(obs: dict, info: dict) -> None:
        seen.setdefault("first", float(info["progress"]))
        seen["last"] = float(info["progress"])

    res = run_flying_laps(env, driver, protocol, on_step=on_step)
    reason = "stuck" if env.stuck and not res.completed else res.stop.get("reason", "")
    applied = perturbed.applied() if isinstance(perturbed, Perturbation) else {}
    return Run(laps_attempted=laps, lap_times_s=[round(t, 3) for t in res.lap_times], valid=list(res.valid),
               metres_driven=seen["last"] - seen["first"], lap_length_m=length,
               attempted_m=protocol.start.run_up_m + laps * length, stop_reason=reason, applied=applied)


# ---- the study ----

def summarise_level(kind: str, level, runs: Sequence[Run]) -> dict:
    """A level's numbers over its runs: completion share, coverage, completed lap times, what was applied."""
    attempted = sum(r.laps_attempted for r in runs)
    completed = sum(r.laps_completed for r in runs)
    times = [t for r in runs for t in r.lap_times_s]
    cover = [r.course_coverage for r in runs]
    out = {"level": level, "label": level_label(kind, level), "laps_attempted": attempted,
           "laps_completed": completed, "completion_share": completed / attempted if attempted else None,
           "course_coverage_mean": float(np.mean(cover)), "course_coverage": [round(c, 4) for c in cover],
           "lap_times_s": times, "lap_time_mean_s": float(np.mean(times)) if times else None,
           "lap_time_std_s": float(np.std(times)) if times else None,
           "valid_laps": sum(v for r in runs for v in r.valid)}
    out["applied"] = _pooled_applied(runs)
    return out


def _pooled_applied(runs: Sequence[Run]) -> dict:
    """The measured perturbation over a level's runs, weighted by frames."""
    if not any(r.applied for r in runs):
        return {}
    frames = sum(r.applied.get("frames", 0) for r in runs)
    out: dict[str, Any] = {"frames": frames}
    for key in ("noise_std_pct", "dropped_pct"):
        vals = [(r.applied[key], r.applied["frames"]) for r in runs if r.applied.get(key) is not None]
        if vals and frames:
            out[key] = sum(v * n for v, n in vals) / sum(n for _, n in vals)
    return out


def perturbation_study(checkpoints: Sequence[str], kind: str, levels: Sequence | None = None, laps: int = 1,
                       max_lap_s: float | None = None, stuck_s: float = DEFAULT_STUCK_S, seed: int = 0,
                       weights: str = "average", explain: str = "value",
                       progress: Callable[[str], None] | None = None) -> dict:
    """Drive every checkpoint at every level of `kind`; the study's JSON-ready result.

    explain: what gradcam-dropout ranks pixels by (`value`: the paper's Guided Grad-CAM of the
    actions; `magnitude`: of the actions' magnitudes, see `pixelracer.analysis.gradcam.ActionModel`)."""
    from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    check_kind(kind)
    if not checkpoints:
        raise ValueError("give at least one checkpoint")
    if int(laps) < 1:
        raise ValueError(f"laps must be >= 1, got {laps}")
    t0 = time.perf_counter()
    loaded = [policy_from_checkpoint(c, weights=weights) for c in checkpoints]
    if kind in IMAGE_KINDS:
        blind = [(c, pol.keys) for c, (pol, _) in zip(checkpoints, loaded) if "image" not in pol.keys]
        if blind:
            path, keys = blind[0]
            raise ValueError(f"--kind {kind} changes the image, and the policy of {path} sees none (it reads "
                             f"{', '.join(keys)}): use --kind noise or cars")
    cfgs = [env_config_from_checkpoint(ck) for _, ck in loaded]
    levels = parse_levels(kind, [str(x) for x in levels] if levels else None, cfgs[0].resolved())
    explainers = [_explainer(pol, explain) if kind == "gradcam-dropout" else None for pol, _ in loaded]
    if progress:
        progress(f"perturbation study: {kind}, levels {', '.join(level_label(kind, x) for x in levels)}; "
                 f"{len(checkpoints)} checkpoint(s) x {laps} lap(s) a level")
    rows = []
    for li, level in enumerate(levels):
        t_level = time.perf_counter()
        runs = []
        for ci, ((pol, _), cfg) in enumerate(zip(loaded, cfgs)):
            level_cfg, wrap = level_setup(kind, level, cfg, explainers[ci], seed + 1000 * li + ci)
            runs.append(drive_flying_laps(level_cfg, pol.driver(deterministic=True), wrap, laps, max_lap_s, stuck_s))
        row = summarise_level(kind, level, runs)
        row["runs"] = [{"checkpoint": c, **r.to_dict()} for c, r in zip(checkpoints, runs)]
        row["wall_s"] = round(time.perf_counter() - t_level, 2)
        rows.append(row)
        if progress:
            progress(_progress_line(row))
    return {"kind": kind, "checkpoints": list(checkpoints), "weights": [p.weights for p, _ in loaded],
            "tasks": [{"scenario": c.scenario, **c.resolved()} for c in cfgs], "laps": int(laps),
            "max_lap_s": max_lap_s, "stuck_s": stuck_s, "seed": seed,
            **({"explain": explain} if kind == "gradcam-dropout" else {}),
            "protocol": "pixelracer.env.flying_lap (rolling start 300 m before the line)",
            "levels": rows, "wall_s": round(time.perf_counter() - t0, 2)}


def _explainer(policy, explain: str):
    from .gradcam import GuidedGradCamExplainer
    return GuidedGradCamExplainer(policy.actor, explain=explain)


def _progress_line(row: dict) -> str:
    lt = f", mean lap {row['lap_time_mean_s']:.2f} s" if row["lap_time_mean_s"] is not None else ""
    applied = row["applied"]
    meas = ""
    if "noise_std_pct" in applied:
        meas = f" (measured noise std {applied['noise_std_pct']:.2f} %)"
    elif "dropped_pct" in applied:
        meas = f" (measured dropout {applied['dropped_pct']:.2f} % of pixels)"
    return (f"  {row['label']:>24}: {row['laps_completed']}/{row['laps_attempted']} laps, coverage "
            f"{row['course_coverage_mean']:.2f} laps{lt}{meas}, {row['wall_s']:.1f} s")


# ---- output ----

def write_study(result: dict, out_dir: str) -> tuple[str, str]:
    """perturb_<kind>.json and perturb_<kind>.png in out_dir; returns their paths."""
    os.makedirs(out_dir, exist_ok=True)
    stem = os.path.join(out_dir, f"perturb_{result['kind']}")
    with open(stem + ".json", "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    plot_study(result, stem + ".png")
    return stem + ".json", stem + ".png"


KIND_TITLES = {"noise": "noise in the on-board values", "dropout": "random pixel dropout",
               "gradcam-dropout": "dropout of the Guided Grad-CAM pixels", "time-of-day": "time of day",
               "cars": "other car models"}


def plot_study(result: dict, path: str) -> None:
    """The paper's perturbation figure: completion share, course coverage and completed lap times per level."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = result["levels"]
    labels = [r["label"] for r in rows]
    x = np.arange(len(rows))
    fig, axes = plt.subplots(1, 3, figsize=(min(16.0, max(9.0, 3 * (1.2 + 0.6 * len(rows)))), 3.4))
    axes[0].bar(x, [100 * (r["completion_share"] or 0) for r in rows], color="tab:blue")
    axes[0].set_ylabel("laps completed (%)")
    axes[0].set_ylim(0, 105)
    for i, r in enumerate(rows):
        axes[1].scatter(np.full(len(r["course_coverage"]), i), r["course_coverage"], color="tab:orange", zorder=3)
    axes[1].bar(x, [r["course_coverage_mean"] for r in rows], color="tab:orange", alpha=0.4)
    attempted = max(run["attempted_m"] / run["lap_length_m"] for r in rows for run in r["runs"])
    axes[1].axhline(attempted, color="k", ls="--", lw=0.8)
    axes[1].annotate("whole run (run-up + laps)", (0.98, attempted), xycoords=("axes fraction", "data"),
                     xytext=(0, -10), textcoords="offset points", ha="right", fontsize=7)
    axes[1].set_ylabel("course coverage (laps)")
    for i, r in enumerate(rows):
        if r["lap_times_s"]:
            axes[2].scatter(np.full(len(r["lap_times_s"]), i), r["lap_times_s"], color="tab:green", s=12, zorder=3)
            axes[2].errorbar(i, r["lap_time_mean_s"], yerr=r["lap_time_std_s"], fmt="_", color="k", ms=14, capsize=3)
        else:
            axes[2].annotate("none", (i, 0.5), xycoords=("data", "axes fraction"), ha="center", fontsize=7,
                             color="gray")
    axes[2].set_ylabel("completed lap times (s)")
    for ax in axes:
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=30 if len(max(labels, key=len)) > 6 else 0, ha="right"
                           if len(max(labels, key=len)) > 6 else "center", fontsize=8)
        ax.set_xlim(-0.6, len(rows) - 0.4)
    task = result["tasks"][0]
    n = len(result["checkpoints"])
    fig.suptitle(f"{KIND_TITLES.get(result['kind'], result['kind'])}: {task['track']}, {task['car']}, "
                 f"{n} polic{'y' if n == 1 else 'ies'} x {result['laps']} lap{'s' if result['laps'] != 1 else ''}",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
