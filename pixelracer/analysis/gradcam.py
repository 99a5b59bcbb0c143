"""Guided Grad-CAM of the vision policy: which pixels push each action (the paper's appendix).

The paper adapts Guided Grad-CAM (Selvaraju et al. 2017) to its policy:

1. a forward pass of image and on-board values gives the action's location a (the mean of the
   truncated Gaussian; the deterministic action, `dist.mode`);
2. the gradient of a with respect to the feature maps A^k of the last convolutional layer,
3. global-average-pooled over the map into one weight w^k per feature map,
4. L = ReLU(sum_k w^k A^k), the Grad-CAM map (4x4 here, upsampled to the image),
5. guided backpropagation: the gradient of a with respect to the image through ReLUs that pass
   only positive gradients,
6. their product, the Guided Grad-CAM map;
7. normalised, and the top 80 % of its range shown (values under 20 % of the frame's maximum are
   noise and hidden), in pink over the frame.

The attribution is Captum's `GuidedGradCam` (an optional dependency: `pip install
'pixelracer[analysis]'` or `pip install captum`), not our own code: `ActionModel` presents the
two-input actor to Captum as a model of the image (attributed, NCHW float) with the on-board values
as an additional forward argument, whose outputs are the two actions. What Captum returns per
colour channel is reduced to one value a pixel: the sum of its positive parts (a positive influence
on the action, as the paper keeps), normalised by the frame's maximum.

    explainer = GuidedGradCamExplainer(policy.actor)
    maps, peaks = explainer.saliency(images, [proprio])   # (N, 2, H, W) in [0, 1]: steering, pedal

`gradcam_study` renders the ego frames at chosen track positions (on the racing line or the centre
line), explains both actions and writes image strips like the paper's figures and a JSON of
per-frame numbers; `pixelracer gradcam` is its command line.
"""
from __future__ import annotations

import json
import math
import os
import re
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import torch
from torch import nn

ACTIONS = ("steering", "pedal")
"""The actor's two actions, in output order: delta steering (+ left) and throttle/brake (+ throttle)."""
DEFAULT_TOP = 0.8
EXPLAIN_MODES = ("value", "magnitude")
LINES = ("racing", "centre")
CORNER_BEFORE_M = 50.0
CORNER_AFTER_M = 100.0
PINK = np.array([255.0, 40.0, 200.0])


class CaptumMissing(ImportError):
    """Captum is not installed; the message says what to install."""


def require_captum():
    """`captum.attr`, imported on first use; CaptumMissing (an ImportError) says how to install it."""
    try:
        import captum.attr as captum_attr
    except ImportError as exc:
        raise CaptumMissing("Guided Grad-CAM needs Captum: pip install 'pixelracer[analysis]' "
                            "(or pip install 'captum>=0.7')") from exc
    return captum_attr


# ---- the actor as Captum sees it ----

class ActionModel(nn.Module):
    """forward(image (B, C, H, W) float in [0, 255], *other inputs) -> (B, 2) deterministic actions.

    actor: a module mapping an observation dict to an action distribution with `.mode` (the
    pixelracer `Actor`); keys: the observation keys it reads, image first (default: the actor's
    `inputs.keys`). explain: `value` (the paper: the action itself, so pink marks what raises it:
    steering to the left, more throttle) or `magnitude` (the action times its sign: what pushes it
    further the way it already goes, e.g. harder to the right for a right-hand steering action).
    """

    def __init__(self, actor: nn.Module, keys: Sequence[str] | None = None, explain: str = "value"):
        super().__init__()
        if explain not in EXPLAIN_MODES:
            raise ValueError(f"unknown explain mode {explain!r}; allowed: {', '.join(EXPLAIN_MODES)}")
        self.actor = actor
        self.keys = tuple(keys if keys is not None else actor_keys(actor))
        if not self.keys or self.keys[0] != "image":
            raise ValueError("Guided Grad-CAM explains a policy that sees the image; "
                             f"this actor reads {list(self.keys)}")
        self.explain = explain

    def forward(self, image: torch.Tensor, *others: torch.Tensor) -> torch.Tensor:
        # the encoder takes (B, H, W, C) and scales it in place: hand it a copy, not Captum's leaf
        obs = {"image": image.permute(0, 2, 3, 1).clone(), **dict(zip(self.keys[1:], others))}
        action = self.actor(obs).mode
        if self.explain == "magnitude":
            action = action * torch.sign(action.detach())
        return action


def actor_keys(actor: nn.Module) -> tuple[str, ...]:
    """The observation keys a pixelracer actor reads, image first."""
    keys = tuple(getattr(getattr(actor, "inputs", None), "keys", ()) or ())
    return tuple(sorted(keys, key=lambda k: k != "image"))


def last_conv_layer(actor: nn.Module) -> nn.Module:
    """The last convolutional layer's output module in the actor's image encoder (the paper's Conv4).

    Grad-CAM reads the rectified feature maps A^k: the ReLU right after the last `Conv2d` when there
    is one, else the convolution itself."""
    encoder = getattr(getattr(actor, "inputs", None), "encoder", None)
    if encoder is None:
        raise ValueError("this actor has no image encoder (a privileged policy reads course points, not pixels): "
                         "Guided Grad-CAM needs a vision or symmetric policy")
    mods = list(encoder.convs)
    last = max(i for i, m in enumerate(mods) if isinstance(m, nn.Conv2d))
    return mods[last + 1] if last + 1 < len(mods) and isinstance(mods[last + 1], nn.ReLU) else mods[last]


def module_name(root: nn.Module, module: nn.Module) -> str:
    """The dotted name of `module` inside `root` (e.g. 'inputs.encoder.convs.5')."""
    return next((name for name, m in root.named_modules() if m is module), type(module).__name__)


# ---- attribution ----

class GuidedGradCamExplainer:
    """Captum's Guided Grad-CAM for both actions of an actor.

    layer: the convolutional layer (default `last_conv_layer(actor)`); interpolate: how the coarse
    Grad-CAM map is upsampled to the image (`bilinear`, or Captum's default `nearest`).
    """

    def __init__(self, actor: nn.Module, layer: nn.Module | None = None, keys: Sequence[str] | None = None,
                 explain: str = "value", interpolate: str = "bilinear"):
        attr = require_captum()
        self.model = ActionModel(actor, keys, explain)
        self.layer = layer if layer is not None else last_conv_layer(actor)
        self.interpolate = interpolate
        self._ggc = attr.GuidedGradCam(self.model, self.layer)

    def attribute(self, images: np.ndarray, others: Sequence[np.ndarray], action: int | Sequence[int]) -> np.ndarray:
        """Captum's raw Guided Grad-CAM (N, H, W, C) for images (N, H, W, C) uint8 and the other inputs
        (each (N, ...)) in the actor's key order; action: 0 (steering) or 1 (pedal), or one per image."""
        x = torch.as_tensor(np.asarray(images), dtype=torch.float32).permute(0, 3, 1, 2).contiguous()
        x.requires_grad_(True)
        extra = tuple(torch.as_tensor(np.asarray(o), dtype=torch.float32) for o in others)
        target = int(action) if np.ndim(action) == 0 else [int(a) for a in action]
        was_training = self.model.actor.training
        self.model.eval()
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Setting backward hooks on ReLU")
                out = self._ggc.attribute(x, target=target, additional_forward_args=extra,
                                          interpolate_mode=self.interpolate)
        finally:
            self.model.actor.train(was_training)   # leave the caller's actor as it was
        return out.detach().permute(0, 2, 3, 1).numpy()

    def saliency(self, images: np.ndarray, others: Sequence[np.ndarray],
                 actions: Sequence[int] = (0, 1)) -> tuple[np.ndarray, np.ndarray]:
        """(maps (N, A, H, W) in [0, 1], peaks (N, A)): each action's normalised Guided Grad-CAM and
        the peak of its positive part before normalising (0: nothing pushes that action up).

        All actions go through Captum in one batch (the images repeated once per action); the images
        do not interact in the network, so this equals one call per action."""
        n, k = len(images), len(actions)
        tiled = np.concatenate([np.asarray(images)] * k)
        tiled_others = [np.concatenate([np.asarray(o)] * k) for o in others]
        raw = self.attribute(tiled, tiled_others, [a for a in actions for _ in range(n)])
        maps, peaks = normalise(positive_per_pixel(raw))
        h, w = maps.shape[1:]
        return maps.reshape(k, n, h, w).transpose(1, 0, 2, 3), peaks.reshape(k, n).T


def positive_per_pixel(attribution: np.ndarray) -> np.ndarray:
    """(..., H, W, C) -> (..., H, W): the sum over colour channels of the positive parts."""
    return np.clip(attribution, 0.0, None).sum(axis=-1)


def normalise(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(maps (N, H, W) divided by each frame's maximum, the maxima (N,)); an all-zero frame stays 0."""
    peak = values.reshape(len(values), -1).max(axis=1)
    safe = np.where(peak > 0, peak, 1.0)
    return (values / safe[:, None, None]).astype(np.float32), peak.astype(np.float64)


def marked(saliency: np.ndarray, top: float = DEFAULT_TOP) -> np.ndarray:
    """The pixels shown: normalised values in the top `top` of the range (>= 1 - top) and above 0."""
    check_top(top)
    return (saliency >= 1.0 - top) & (saliency > 0.0)


def check_top(top: float) -> None:
    if not (isinstance(top, (int, float)) and 0.0 < top <= 1.0):
        raise ValueError(f"top must be a fraction in (0, 1] (0.8: the paper's top 80 %), got {top!r}")


def overlay(frame: np.ndarray, saliency: np.ndarray, top: float = DEFAULT_TOP) -> np.ndarray:
    """The frame (H, W, 3 or 1) uint8 with the marked pixels in pink, more opaque where stronger."""
    rgb = np.repeat(frame, 3, axis=-1) if frame.shape[-1] == 1 else frame
    base = rgb.astype(np.float64) * 0.8
    alpha = np.where(marked(saliency, top), 0.35 + 0.65 * saliency, 0.0)[..., None]
    return np.clip(base * (1.0 - alpha) + PINK * alpha, 0, 255).astype(np.uint8)


# ---- track positions ----

@dataclass(frozen=True)
class Position:
    """Where a frame is taken: arc length s (m), lateral offset (m, + left), heading offset (rad)
    from the centre line's direction, speed (m/s)."""

    s: float
    offset: float
    heading_offset: float
    speed: float

    def reset_options(self) -> dict:
        return {"s": self.s, "offset": self.offset, "heading_offset": self.heading_offset, "speed": self.speed}


@dataclass(frozen=True)
class Strip:
    """A row of frames of one figure: a name, a label and its arc lengths (m)."""

    name: str
    label: str
    s: tuple[float, ...]


def corner_sections(track) -> dict[str, tuple[float, float]]:
    """The track file's named corners as sections from CORNER_BEFORE_M before to CORNER_AFTER_M after."""
    corners = track.meta.get("corners") or []
    return {str(c["name"]): (float(c["s"]) - CORNER_BEFORE_M, float(c["s"]) + CORNER_AFTER_M)
            for c in corners if isinstance(c, dict) and "name" in c and "s" in c}


_RANGE = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*-\s*(\d+(?:\.\d*)?)\s*$")


def resolve_section(track, name: str) -> tuple[str, float, float]:
    """(label, from, to) of a section: 'FROM-TO' in metres or a named corner of the track
    (case-insensitive; a unique part of the name is enough)."""
    m = _RANGE.match(name)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if not a < b:
            raise ValueError(f"section {name!r}: FROM must be smaller than TO (metres along the lap)")
        return f"{a:.0f}-{b:.0f} m", a, b
    corners = corner_sections(track)
    if not corners:
        raise ValueError(f"track {track.name!r} has no named corners; "
                         "give sections as FROM-TO in metres (e.g. 100-250)")
    hits = [k for k in corners if k.lower() == name.lower()] or [k for k in corners if name.lower() in k.lower()]
    if len(hits) != 1:
        what = "matches several corners" if hits else "is no corner of"
        raise ValueError(f"section {name!r} {what} {track.name}; named corners: {', '.join(corners)} "
                         "(or give FROM-TO in metres)")
    a, b = corners[hits[0]]
    return f"{hits[0]} ({a:.0f}-{b:.0f} m)", a, b


def strips_for(track, s_values: Sequence[float], sections: Sequence[str], frames: int) -> list[Strip]:
    """The figures to draw: one strip of the --s positions, one per section (`frames` frames each);
    with neither, `frames` frames evenly around the lap."""
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    strips = []
    if s_values:
        strips.append(Strip("positions", "chosen positions", tuple(float(s) for s in s_values)))
    for name in sections:
        label, a, b = resolve_section(track, name)
        strips.append(Strip(_slug(label), label, tuple(np.linspace(a, b, frames).round(1).tolist())))
    if not strips:
        s = (np.arange(frames) + 0.5) * track.length / frames
        strips.append(Strip("lap", "around the lap", tuple(s.round(1).tolist())))
    return strips


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")[:60] or "section"


def line_positions(reference, s_values: Sequence[float], line: str = "racing",
                   speed: float | None = None) -> list[Position]:
    """Poses at arc lengths s on the racing line (its offset and heading) or the centre line, at the
    reference speed profile's speed there (or `speed` m/s)."""
    if line not in LINES:
        raise ValueError(f"unknown line {line!r}; allowed: {', '.join(LINES)}")
    length = reference.track.length
    out = []
    for s in s_values:
        s = float(s) % length
        # the flying start `run_up_m` before the line stands at s = length - run_up_m, on the racing line
        start = reference.flying_start(run_up_m=(length - s) % length)
        v = float(start.speed if speed is None else speed)
        if line == "racing":
            out.append(Position(s, float(start.offset), float(start.heading_offset), v))
        else:
            out.append(Position(s, 0.0, 0.0, v))
    return out


def observe_at(env, positions: Sequence[Position]) -> list[dict]:
    """The env's first observation after a deterministic reset at each position."""
    frames = []
    for p in positions:
        obs, _ = env.reset(options=p.reset_options())
        frames.append({k: np.array(v) for k, v in obs.items()})
    return frames


# ---- per-frame numbers ----

def frame_numbers(saliency: np.ndarray, peak: float, top: float, mirror: np.ndarray | None) -> dict:
    """Numbers of one action's map (H, W) in [0, 1]: where the attribution mass lies."""
    h, w = saliency.shape
    mass = float(saliency.sum())
    out: dict[str, Any] = {"peak": peak, "marked_share": float(marked(saliency, top).mean())}
    if mass <= 0.0:
        return {**out, "centroid_xy": None, "upper_half_share": None, "mirror_share": None}
    ys, xs = np.mgrid[0:h, 0:w]
    out["centroid_xy"] = [round(float((xs * saliency).sum() / mass / (w - 1)), 4),
                          round(float((ys * saliency).sum() / mass / (h - 1)), 4)]
    out["upper_half_share"] = round(float(saliency[: h // 2].sum() / mass), 4)
    has_mirror = mirror is not None and bool(mirror.any())
    out["mirror_share"] = round(float(saliency[mirror].sum() / mass), 4) if has_mirror else None
    return out


# ---- figures ----

def plot_strip(frames: np.ndarray, maps: np.ndarray, titles: Sequence[str], heading: str, path: str,
               top: float = DEFAULT_TOP) -> None:
    """One figure: the frames in a row, and below them each action's Guided Grad-CAM in pink."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(frames)
    rows = [("frame", None)] + [(a, i) for i, a in enumerate(ACTIONS)]
    fig, axes = plt.subplots(len(rows), n, figsize=(1.6 * n + 0.6, 1.7 * len(rows) + 0.4), squeeze=False)
    for r, (label, a) in enumerate(rows):
        for c in range(n):
            ax = axes[r, c]
            img = frames[c] if a is None else overlay(frames[c], maps[c, a], top)
            ax.imshow(img.squeeze() if img.shape[-1] == 1 else img, interpolation="nearest",
                      cmap="gray" if img.shape[-1] == 1 else None)
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(titles[c], fontsize=8)
            if c == 0:
                ax.set_ylabel(label, fontsize=9)
    fig.suptitle(heading, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# ---- the study ----

@dataclass
class GradCamStudy:
    """What `gradcam_study` did: the JSON it wrote, and the PNG and JSON paths."""

    summary: dict
    figures: list[str] = field(default_factory=list)
    json_path: str = ""


def gradcam_study(checkpoint: str, out_dir: str, s_values: Sequence[float] = (), sections: Sequence[str] = (),
                  frames: int = 5, line: str = "racing", speed: float | None = None, top: float = DEFAULT_TOP,
                  explain: str = "value", weights: str = "average") -> GradCamStudy:
    """Guided Grad-CAM of a checkpoint's policy at track positions: PNG strips and gradcam.json in out_dir."""
    from ..env import RacingEnv
    from ..reference import compute_reference
    from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    t0 = time.perf_counter()
    check_top(top)
    if speed is not None and not (math.isfinite(speed) and speed >= 0):
        raise ValueError(f"speed must be a finite number >= 0 (m/s), got {speed}")
    policy, ck = policy_from_checkpoint(checkpoint, weights=weights)
    explainer = GuidedGradCamExplainer(policy.actor, explain=explain)
    env_cfg = env_config_from_checkpoint(ck)
    names = env_cfg.resolved()
    env = RacingEnv(env_cfg)
    track = env.core.track
    strips = strips_for(track, s_values, sections, frames)
    reference = compute_reference(track, names["car"], names["tyre"])
    os.makedirs(out_dir, exist_ok=True)
    mirror = getattr(env.core.renderer, "notch_mask", None)
    result = {"checkpoint": checkpoint, "agent": ck["agent_config"]["variant"], "weights": policy.weights,
              "task": {"scenario": env_cfg.scenario, **names}, "line": line, "explain": explain, "top": top,
              "layer": module_name(policy.actor, explainer.layer),
              "actions": list(ACTIONS), "strips": []}
    figures = []
    for strip in strips:
        positions = line_positions(reference, strip.s, line, speed)
        obs = observe_at(env, positions)
        images = np.stack([o["image"] for o in obs])
        others = [np.stack([o[k] for o in obs]) for k in explainer.model.keys[1:]]
        maps, peaks = explainer.saliency(images, others)
        acts = policy.act({k: np.stack([o[k] for o in obs]) for k in policy.keys}, deterministic=True)
        path = os.path.join(out_dir, f"gradcam_{strip.name}.png")
        titles = [f"s = {p.s:.0f} m" for p in positions]
        plot_strip(images, maps, titles, f"Guided Grad-CAM, {track.name} {strip.label} ({line} line; pink: the top "
                                          f"{top:.0%} pushing each action up)", path, top)
        figures.append(path)
        result["strips"].append({"name": strip.name, "label": strip.label, "figure": os.path.basename(path),
                                 "frames": [_frame_entry(p, acts[i], maps[i], peaks[i], top, mirror)
                                            for i, p in enumerate(positions)]})
    result["wall_s"] = round(time.perf_counter() - t0, 2)
    json_path = os.path.join(out_dir, "gradcam.json")
    with open(json_path, "w") as f:
        json.dump(result, f, indent=2)
        f.write("\n")
    return GradCamStudy(result, figures, json_path)


def _frame_entry(p: Position, action: np.ndarray, maps: np.ndarray, peaks: np.ndarray, top: float,
                 mirror: np.ndarray | None) -> dict:
    return {"s_m": round(p.s, 1), "offset_m": round(p.offset, 3), "heading_offset_rad": round(p.heading_offset, 5),
            "speed_mps": round(p.speed, 3),
            "action": {a: round(float(action[i]), 5) for i, a in enumerate(ACTIONS)},
            "attribution": {a: frame_numbers(maps[i], float(peaks[i]), top, mirror) for i, a in enumerate(ACTIONS)}}
