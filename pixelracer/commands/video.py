"""`pixelracer video --scenario monza --driver builtin --out lap.mp4 [--size 256] [--seconds N]`:
a lap as video, the ego view beside a track map with the car marker.

`--checkpoint FILE` (a training checkpoint or a `pixelracer export` policy, e.g. policies/*.pt)
lets the trained policy drive instead, deterministically, on the track, car and tyre it was
trained on; the ego view is rendered at `--size` for the video while the policy sees its own
64x64 observation."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .options import positive_float

DRIVERS = ("builtin",)
FPS = 10  # one frame per control step


def add_parameters(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="monza", help="scenario name (monza, tokyo, spa)")
    p.add_argument("--track", help="override the scenario's track (name or .yaml/.csv path)")
    p.add_argument("--car", help="override the scenario's car")
    p.add_argument("--tyre", help="override the scenario's tyre compound")
    p.add_argument("--driver", default="builtin", choices=DRIVERS, help="who drives")
    p.add_argument("--checkpoint", help="a trained policy drives instead (its own track, car and tyre)")
    p.add_argument("--weights", default="average", choices=("average", "current"),
                   help="with --checkpoint: the averaged actor (what evaluations drive) or the current one")
    p.add_argument("--out", default="lap.mp4", help="output file: .mp4 (needs imageio[ffmpeg]) or .gif")
    p.add_argument("--size", type=int, default=256, help="ego view size in pixels")
    p.add_argument("--seconds", type=positive_float, default=None, help="length of the video (default: one flying lap)")
    p.add_argument("--frames-dir", help="also write every Nth frame as PNG here (see --frame-every)")
    p.add_argument("--frame-every", type=int, default=50)


def add_parser(sub) -> None:
    p = sub.add_parser("video", help="a lap as video: ego view and track map with the car")
    add_parameters(p)
    p.set_defaults(func=run)


class _MapPanel:
    """The track map drawn once; the car marker is stamped on a copy each frame."""

    def __init__(self, track, line_xy: np.ndarray, size: int):
        from PIL import Image, ImageDraw
        self.size = size
        s = np.linspace(0.0, track.length, max(400, int(track.length / 3.0)))
        left, right = track.edges(s)
        pts = np.vstack([left[:, :2], right[:, :2]])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        self.scale = 0.92 * size / float(max(hi - lo))
        self.offset = (lo + hi) / 2.0
        img = Image.new("RGB", (size, size), (24, 28, 32))
        draw = ImageDraw.Draw(img)
        for edge in (left, right):
            draw.line([self._px(p) for p in edge[:, :2]] + [self._px(edge[0, :2])], fill=(170, 170, 170), width=1)
        draw.line([self._px(p) for p in line_xy] + [self._px(line_xy[0])], fill=(60, 140, 220), width=1)
        self.base = img

    def _px(self, p) -> tuple[float, float]:
        q = (np.asarray(p) - self.offset) * self.scale
        return float(self.size / 2 + q[0]), float(self.size / 2 - q[1])

    def frame(self, x: float, y: float, text: str) -> np.ndarray:
        from PIL import ImageDraw
        img = self.base.copy()
        draw = ImageDraw.Draw(img)
        cx, cy = self._px((x, y))
        r = max(3, self.size // 60)
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=(255, 60, 40))
        draw.text((6, 6), text, fill=(255, 255, 255))
        return np.asarray(img)


def check_out(path: Path) -> None:
    """Check --out before anything is computed or written: a .mp4 (with imageio's ffmpeg installed) or
    .gif in an existing folder."""
    suffix = path.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ValueError(f"--out must end in .mp4 or .gif, got {path.name!r}")
    if suffix == ".mp4":
        try:
            import imageio.v2  # noqa: F401
            import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary ships in its wheel)
        except ImportError:
            raise ValueError("writing .mp4 needs imageio with ffmpeg: pip install 'pixelracer[video]' "
                             "(or write a .gif, which needs only Pillow)") from None
    if not path.parent.is_dir():
        raise FileNotFoundError(f"--out {str(path)!r}: the folder {str(path.parent)!r} does not exist")


def _writer(path: Path):
    """An object with append(frame) and close(): imageio's ffmpeg for .mp4, Pillow for .gif."""
    check_out(path)
    suffix = path.suffix.lower()
    if suffix == ".mp4":
        import imageio.v2 as imageio
        w = imageio.get_writer(str(path), fps=FPS, codec="libx264", quality=7, macro_block_size=8)
        return _Appender(w.append_data, w.close)
    if suffix == ".gif":
        frames: list = []

        def close():
            from PIL import Image
            imgs = [Image.fromarray(f) for f in frames]
            imgs[0].save(str(path), save_all=True, append_images=imgs[1:], duration=int(1000 / FPS), loop=0)
        return _Appender(frames.append, close)
    raise ValueError(f"--out must end in .mp4 or .gif, got {path.name!r}")


class _Appender:
    def __init__(self, append, close):
        self.append, self.close = append, close


def run(args: argparse.Namespace) -> int:
    from ..env.flying_lap import run_flying_laps
    from ..reference import builtin_driver, builtin_env, driver_config_for, scenario_reference
    from ..render import Renderer
    from ..scenarios import get_scenario
    if not 32 <= args.size <= 1024:
        raise ValueError(f"--size must lie in [32, 1024], got {args.size}")
    out = Path(args.out)
    check_out(out)                     # nothing is written before every option is checked
    if args.checkpoint:
        env, driver, ref, condition, protocol = _policy_setup(args)
    else:
        ref = scenario_reference(args.scenario, track=args.track, car=args.car, tyre=args.tyre)
        condition = get_scenario(args.scenario).condition
        overridden = any((args.track, args.car, args.tyre))
        protocol = _protocol(ref.protocol(laps=1), args.seconds)
        env = builtin_env(ref, protocol, condition=condition)
        driver = builtin_driver(ref, driver_config_for(None if overridden else args.scenario), env.proprio_names)
    renderer = Renderer(ref.track, condition=condition, size=args.size, mirror="on")
    panel = _MapPanel(ref.track, ref.line.xy, args.size)
    world = env.core.world
    count = {"n": 0}
    limit = None if args.seconds is None else int(round(args.seconds * FPS))
    frames_dir = Path(args.frames_dir) if args.frames_dir else None
    writer = _writer(out)
    if frames_dir:
        frames_dir.mkdir(parents=True, exist_ok=True)

    def on_step(obs, info):
        if limit is not None and count["n"] >= limit:
            return
        ego = renderer.render(*world.pose())[0]
        lap = info["current_lap_time"]
        text = f"{info['speed'] * 3.6:5.0f} km/h  gear {info['gear']}  lap {info['lap_count'] + 1}" + \
               (f"  {lap:6.2f} s" if lap is not None else "  out-lap")
        frame = np.concatenate([ego, panel.frame(info["position"][0], info["position"][1], text)], axis=1)
        writer.append(frame)
        if frames_dir and count["n"] % max(1, args.frame_every) == 0:
            from PIL import Image
            Image.fromarray(frame).save(frames_dir / f"frame_{count['n']:05d}.png")
        count["n"] += 1

    res = run_flying_laps(env, driver, protocol, on_step=on_step) if limit is None else \
        _run_for(env, driver, protocol, on_step, limit)
    writer.close()
    laps = ", ".join(f"{t:.3f}" for t in res.lap_times) if res else ""
    print(f"wrote {out} ({count['n']} frames at {FPS} fps){'; laps: ' + laps if laps else ''}")
    return 0


def _protocol(protocol, seconds: float | None):
    """The one-lap protocol, or (with --seconds) as many laps as fit in that time from the same start."""
    from ..env.flying_lap import FlyingLapProtocol
    if seconds is None:
        return protocol
    if seconds <= 0:
        raise ValueError(f"--seconds must be > 0, got {seconds}")
    return FlyingLapProtocol(laps=10_000, start=protocol.start, max_lap_s=seconds)


def _policy_setup(args: argparse.Namespace):
    """(env, driver, reference, condition, protocol) for a checkpoint's policy on its own task."""
    from ..env import RacingEnv
    from ..env.flying_lap import as_driver, flying_lap_config
    from ..reference.reference import compute_reference
    from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    from ..train.evaluate import track_length
    if any((args.track, args.car, args.tyre)):
        raise ValueError("--checkpoint drives the policy on the track, car and tyre it was trained on; "
                         "drop --track/--car/--tyre")
    policy, ck = policy_from_checkpoint(args.checkpoint, weights=args.weights)
    env_cfg = env_config_from_checkpoint(ck)
    names = env_cfg.resolved()
    ref = compute_reference(names["track"], names["car"], names["tyre"])
    protocol = _protocol(ref.protocol(laps=1), args.seconds)
    env = RacingEnv(flying_lap_config(env_cfg, protocol, track_length(env_cfg)))
    return env, as_driver(policy.driver(deterministic=True)), ref, names["condition"], protocol


def _run_for(env, driver, protocol, on_step, frames: int):
    """Drive for a fixed number of control steps (the --seconds case)."""
    obs, info = env.reset(options=protocol.reset_options(env.core.track.length))
    if hasattr(driver, "reset"):
        driver.reset(obs, info)
    on_step(obs, info)
    for _ in range(frames - 1):
        obs, _, term, trunc, info = env.step(driver(obs, info))
        on_step(obs, info)
        if term or trunc:
            break
    return None
