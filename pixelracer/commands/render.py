"""`pixelracer render`: write one ego-camera frame, or a contact sheet of frames along the lap, as PNG."""
from __future__ import annotations

import argparse

import numpy as np

from .options import finite_float


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render the driver's view at a track position (or a contact sheet) to PNG")
    p.add_argument("--scenario", default=None, help="scenario (sets track and condition): monza, tokyo, spa")
    p.add_argument("--track", default=None, help="track name or file (overrides the scenario's)")
    p.add_argument("--condition", default=None, help="visual condition (overrides the scenario's; default day_clear)")
    p.add_argument("--s", type=finite_float, default=0.0, help="arc length along the lap (m)")
    p.add_argument("--offset", type=finite_float, default=0.0, help="lateral offset from the centre line (m, + left)")
    p.add_argument("--heading", type=finite_float, default=0.0, help="heading offset from the track direction (deg)")
    p.add_argument("--size", type=str, default="256", help="image size: N or HxW (default 256; the agent sees 64)")
    p.add_argument("--mirror", choices=("on", "masked", "off"), default="on")
    p.add_argument("--seed", type=int, default=0, help="procedural scenery seed")
    p.add_argument("--sheet", action="store_true", help="write a contact sheet of frames along the lap instead")
    p.add_argument("--frames", type=int, default=24, help="frames on the contact sheet (default 24)")
    p.add_argument("--scale", type=int, default=4, help="nearest-neighbour upscaling on the sheet (default 4)")
    p.add_argument("--out", required=True, help="output PNG path")
    p.set_defaults(func=run)


def _size(text: str):
    t = text.lower().replace(" ", "")
    try:
        if "x" in t:
            h, w = t.split("x")
            return int(h), int(w)
        return int(t)
    except ValueError:
        raise ValueError(f"impossible image size {text!r}; allowed: N or HxW with integers in [8, 4096]") from None


def resolve(args) -> tuple[str, str]:
    track, cond = "oval", "day_clear"
    if args.scenario:
        from ..scenarios import get_scenario
        sc = get_scenario(args.scenario)
        track, cond = sc.track, sc.condition
    if args.track:
        track = args.track
    if args.condition:
        cond = args.condition
    return track, cond


def contact_sheet(renderer, frames: int = 24, scale: int = 4, cols: int = 6) -> np.ndarray:
    """Frames at equal spacing along the lap (centre line), upscaled and labelled with s (m)."""
    from PIL import Image, ImageDraw
    L = renderer.track.length
    s = (np.arange(frames) + 0.5) * L / frames
    imgs = renderer.render_at(s)
    h, w = imgs.shape[1] * scale, imgs.shape[2] * scale
    rows = (frames + cols - 1) // cols
    pad, lab = 4, 14
    sheet = Image.new("RGB", (cols * (w + pad) + pad, rows * (h + lab + pad) + pad), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for k in range(frames):
        r, c = divmod(k, cols)
        x0, y0 = pad + c * (w + pad), pad + r * (h + lab + pad)
        im = Image.fromarray(imgs[k]).resize((w, h), Image.NEAREST)
        sheet.paste(im, (x0, y0 + lab))
        draw.text((x0 + 2, y0 + 1), f"s = {s[k]:.0f} m", fill=(0, 0, 0))
    return np.asarray(sheet)


def run(args: argparse.Namespace) -> int:
    from PIL import Image

    from ..render import Renderer
    from ..sim.track import load_track
    track_name, cond = resolve(args)
    track = load_track(track_name)
    size = _size(args.size) if not args.sheet or args.size != "256" else 64
    r = Renderer(track, condition=cond, size=size, mirror=args.mirror, seed=args.seed)
    if args.sheet:
        img = contact_sheet(r, args.frames, args.scale)
        what = f"contact sheet of {args.frames} frames"
    else:
        img = r.render_at(args.s, args.offset, np.radians(args.heading))[0]
        what = f"frame at s = {args.s:.1f} m"
    Image.fromarray(img).save(args.out)
    print(f"wrote {args.out}: {what} on {track.name} ({cond}), {r.height}x{r.width}, mirror {args.mirror}")
    return 0
