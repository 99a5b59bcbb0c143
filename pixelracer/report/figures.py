"""The report's figures as bytes: training curves and leaderboards (matplotlib PNG), and a short GIF
of a lap (the ego view beside the track map, `pixelracer video`'s panels) from a driven run or a
stored trajectory."""
from __future__ import annotations

import io
import math
import os
import tempfile
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

GIF_FPS = 10
GIF_COLORS = 64


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _png(fig) -> bytes:
    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()


def _reference_lines(ax, reference_s: float | None, builtin_s: float | None) -> None:
    for value, name, style in ((builtin_s, "built-in AI", "--"), (reference_s, "reference lap", ":")):
        if value is not None:
            ax.axhline(value, color="k", linestyle=style, linewidth=1.1, label=f"{name} {value:.3f} s")


def training_curve_png(history: Sequence[dict], reference_s: float | None = None,
                       builtin_s: float | None = None) -> bytes:
    """Per epoch: every evaluation lap (filled: valid, hollow: invalid) and the best valid lap so far;
    below, the metres the evaluation drove."""
    plt = _pyplot()
    fig, (ax, ax_m) = plt.subplots(2, 1, figsize=(8, 5.2), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    best, best_x, best_y = None, [], []
    for e in history:
        ep = int(e["epoch"])
        times, valid = e.get("eval_lap_times") or [], e.get("eval_valid") or []
        for t, ok in zip(times, valid):
            ax.plot(ep, t, "o", color="C0", mfc="C0" if ok else "none", ms=6)
        lap = e.get("eval_best_valid_lap_s")
        if lap is not None and (best is None or lap < best):
            best = lap
        if best is not None:
            best_x.append(ep)
            best_y.append(best)
    if best_x:
        ax.step(best_x, best_y, where="post", color="C1", label="best valid lap so far")
    ax.plot([], [], "o", color="C0", label="valid evaluation lap")
    ax.plot([], [], "o", color="C0", mfc="none", label="invalid evaluation lap")
    _reference_lines(ax, reference_s, builtin_s)
    ax.set_ylabel("lap time (s)")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    ax.set_title("evaluation laps per epoch (deterministic policy, flying laps)", fontsize=10)
    xs = [int(e["epoch"]) for e in history]
    ax_m.plot(xs, [e.get("eval_progress_m") or 0.0 for e in history], "s-", color="C2", ms=4)
    from matplotlib.ticker import MaxNLocator
    ax_m.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_m.set_ylabel("metres driven")
    ax_m.set_xlabel("epoch")
    ax_m.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def leaderboard_png(entries: Sequence[Any], reference_s: float | None = None, builtin_s: float | None = None,
                    top: int = 15, mine: Callable[[Any], bool] = lambda e: False) -> bytes | None:
    """The ranked drivers' best laps as dots (a ring: this run's), with the reference lap and the
    built-in AI as lines (None when nobody set a valid lap)."""
    ranked = [e for e in entries if e.best_lap_s is not None][:top]
    if not ranked:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 1.2 + 0.32 * len(ranked)))
    colors = {"policy": "C0", "builtin": "C7", "reference": "C2", "human": "C3"}
    names = [f"{e.rank}. {e.driver_name}" + (f" [{e.checkpoint_sha256[:8]}]" if e.checkpoint_sha256 else "")
             for e in ranked]
    for i, e in enumerate(ranked):
        ax.plot(e.best_lap_s, i, "o", ms=8, color=colors.get(e.driver_kind, "C4"),
                mec="k" if mine(e) else "none", mew=2.0)
        ax.annotate(f" {e.best_lap_s:.3f} s", (e.best_lap_s, i), va="center", fontsize=8)
    for kind, color in colors.items():
        if any(e.driver_kind == kind for e in ranked):
            ax.plot([], [], "o", color=color, label=kind)
    for value, name, style in ((builtin_s, "built-in AI", "--"), (reference_s, "reference lap", ":")):
        if value is not None:
            ax.axvline(value, color="k", linestyle=style, linewidth=1.1, label=f"{name} {value:.3f} s")
    ax.set_yticks(range(len(ranked)), names, fontsize=8)
    ax.set_ylim(len(ranked) - 0.5, -0.5)
    xs = [e.best_lap_s for e in ranked] + [v for v in (reference_s, builtin_s) if v is not None]
    span = max(xs) - min(xs) or 1.0
    ax.set_xlim(min(xs) - 0.08 * span, max(xs) + 0.22 * span)
    ax.set_xlabel("best valid lap (s)")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    return _png(fig)


def reference_png(reference: Any) -> bytes:
    """`pixelracer reference --plot`'s figure (racing line coloured by speed, speed trace) as PNG bytes."""
    from ..reference.plot import plot_reference
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "reference.png")
        plot_reference(reference, path)
        with open(path, "rb") as f:
            return f.read()


# ---------------------------------------------------------------------------------------------
# a lap as a GIF

@dataclass
class LapFrames:
    """A lap (or a run) as poses: (x, y, z, yaw, pitch, roll) per control step, with the speed (m/s)
    and the lap clock (s) of each, and what the frames show (`label`)."""

    pose: np.ndarray          # (steps, 6)
    speed: np.ndarray
    clock: np.ndarray
    label: str
    lap_time_s: float | None = None
    valid: bool | None = None


def frames_from_drive(env: Any, driver: Any, protocol: Any) -> LapFrames:
    """Drive `driver` under `protocol` (one lap) in `env` and keep the first timed lap's poses (or, when
    no lap is completed, the whole run's)."""
    from ..env.flying_lap import run_flying_laps
    world = env.core.world
    poses, speeds, clocks, laps, timed = [], [], [], [], []

    def on_step(obs, info):
        poses.append(np.array([c[0] for c in world.pose()]))
        speeds.append(info["speed"])
        clock = info["current_lap_time"]
        clocks.append(clock if clock is not None else float("nan"))
        laps.append(info["lap_count"])
        timed.append(clock is not None)

    res = run_flying_laps(env, driver, protocol, on_step=on_step)
    laps_a, timed_a = np.asarray(laps), np.asarray(timed)
    if res.lap_times:
        keep = (timed_a & (laps_a == 0)) | (np.r_[False, laps_a[1:] > laps_a[:-1]] & (laps_a == 1))
        label = f"lap 1: {res.lap_times[0]:.3f} s, {'valid' if res.valid[0] else 'invalid'}"
        lap_t, valid = res.lap_times[0], res.valid[0]
    else:
        keep = np.ones(len(poses), dtype=bool)
        label = f"no lap completed ({res.stop.get('reason', 'stopped')}): the whole run"
        lap_t, valid = None, None
    idx = np.nonzero(keep)[0]
    return LapFrames(np.asarray(poses)[idx], np.asarray(speeds)[idx], np.asarray(clocks)[idx], label, lap_t, valid)


def frames_from_trajectory(track: Any, traj: dict[str, np.ndarray], label: str, lap_time_s: float | None = None,
                           valid: bool | None = None) -> LapFrames:
    """A stored lap's poses from its trajectory (t, s, x, y, speed): the lateral offset from x, y; the
    heading from the path's direction; height, pitch and roll from the track there."""
    from ..render.renderer import Renderer
    missing = [k for k in ("t", "s", "x", "y", "speed") if k not in traj]
    if missing:
        raise ValueError(f"the stored trajectory lacks {', '.join(missing)}")
    s = np.asarray(traj["s"], dtype=np.float64)
    xy = np.stack([np.asarray(traj["x"], dtype=np.float64), np.asarray(traj["y"], dtype=np.float64)], axis=1)
    centre = track.to_world(s, np.zeros_like(s))[:, :2]
    h = track.heading(s)
    n = (xy[:, 0] - centre[:, 0]) * -np.sin(h) + (xy[:, 1] - centre[:, 1]) * np.cos(h)
    d = np.gradient(xy, axis=0) if len(xy) > 1 else np.array([[math.cos(h[0]), math.sin(h[0])]])
    yaw = np.arctan2(d[:, 1], d[:, 0])
    hoff = np.angle(np.exp(1j * (yaw - h)))
    pose = np.stack(Renderer(track, size=8, mirror="off").pose_at(s, n, hoff), axis=1)
    return LapFrames(pose, np.asarray(traj["speed"], dtype=np.float64), np.asarray(traj["t"], dtype=np.float64),
                     label, lap_time_s, valid)


def _shared_palette(images: list, colors: int = GIF_COLORS) -> list:
    """The frames in one palette of `colors` (from a mosaic of up to 8 of them), without dithering:
    about half the bytes of a palette a frame, and no flicker between frames."""
    from PIL import Image
    w, h = images[0].size
    sample = images[::max(1, len(images) // 8)][:8]
    mosaic = Image.new("RGB", (w, h * len(sample)))
    for i, img in enumerate(sample):
        mosaic.paste(img, (0, h * i))
    palette = mosaic.quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
    return [img.quantize(palette=palette, dither=Image.Dither.NONE) for img in images]


def lap_gif(track: Any, condition: str, frames: LapFrames, size: int = 96, seconds: float = 5.0,
            mirror: str = "on") -> tuple[bytes, dict]:
    """A GIF of the lap at GIF_FPS: `seconds` x GIF_FPS frames spread evenly over it (a time-lapse), each
    the ego view (`size` px) beside the track map with the path and the car. Returns (bytes, facts)."""
    from PIL import Image

    from ..commands.video import _MapPanel   # pixelracer video's map panel (track, path, car marker)
    from ..render import Renderer
    if not 32 <= size <= 256:
        raise ValueError(f"the GIF's size must lie in [32, 256] pixels, got {size}")
    if len(frames.pose) == 0:
        raise ValueError("no frames to make a GIF of")
    count = max(1, min(len(frames.pose), int(round(seconds * GIF_FPS))))
    idx = np.unique(np.linspace(0, len(frames.pose) - 1, count).round().astype(int))
    renderer = Renderer(track, condition=condition, size=size, mirror=mirror)
    panel = _MapPanel(track, frames.pose[:, :2], size)
    images = []
    for i in idx:
        p = frames.pose[i]
        ego = renderer.render(*[np.array([v]) for v in p])[0]
        clock = frames.clock[i]
        text = f"{frames.speed[i] * 3.6:.0f} km/h" + ("" if not np.isfinite(clock) else f" {clock:.1f} s")
        images.append(Image.fromarray(np.concatenate([ego, panel.frame(p[0], p[1], text)], axis=1)))
    images = _shared_palette(images)
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / GIF_FPS),
                   loop=0, optimize=True)
    facts = {"frames": len(images), "seconds": len(images) / GIF_FPS, "width": 2 * size, "height": size,
             "speedup": (len(frames.pose) / 10.0) / max(len(images) / GIF_FPS, 1e-9), "bytes": buf.tell()}
    return buf.getvalue(), facts
