"""The actor and the quantile critics, for two presets and three variants.

Presets (sizes in `PRESETS`; parameter counts in docs/agent.md):

- `paper`: exactly the appendix table 'Model architecture'. Actor: four 4x4 stride-2 ReLU
  convolutions (64, 128, 256, 512 filters) on the 64x64x3 image, a 128-unit ReLU layer,
  concatenated with the 17 on-board values into four 2048-unit ReLU layers and 4 tanh outputs.
  Critic: four 2048-unit ReLU layers and 32 linear outputs (quantiles).
- `compact`: sized for 2 CPU cores (a gradient step at batch 256 within about 1/15 s): three 4x4
  ReLU convolutions of (16, 32, 64) filters with strides (4, 2, 2), i.e. 64 -> 16 -> 8 -> 4, the
  same 4x4 final grid as the paper's; the first layer is a non-overlapping 4x4 patch layer because
  on a CPU the 64x64 stride-2 layers cost most of a step (measured in docs/agent.md). Then a
  64-unit image feature, two 256-unit layers for the actor and two 256-unit layers per critic.

Variants (what each network sees):

- `vision` (the paper's agent): actor <- image + proprio; critic <- course + proprio + action.
- `symmetric` (ablation): actor as vision; critic <- image + proprio + action through the critic's
  own convolutional encoder (one per twin critic).
- `privileged` (GT Sophy-like baseline): actor <- course + proprio (no image); critic as vision.

The table lists the critic's input as 531 (the course points alone). A Q-function needs the action
it scores, and the paper's asymmetric critic replaces only the image by the course points, so we
read its input as course (531) + proprio (17) + action (2) = 550 (docs/agent.md).

Inputs arrive raw (uint8 images, SI-unit vectors) and are scaled by the fixed constants of
`normalization.py` inside the networks, so a checkpoint is a self-contained policy.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from .distributions import head_to_distribution
from .normalization import IMAGE_SCALE, course_scale, proprio_scale

ACTION_DIM = 2


@dataclass(frozen=True)
class NetSizes:
    conv_channels: tuple[int, ...]
    conv_kernel: int
    conv_strides: tuple[int, ...]
    image_feature: int
    actor_hidden: tuple[int, ...]
    critic_hidden: tuple[int, ...]


PRESETS = {
    "paper": NetSizes(conv_channels=(64, 128, 256, 512), conv_kernel=4, conv_strides=(2, 2, 2, 2), image_feature=128,
                      actor_hidden=(2048, 2048, 2048, 2048), critic_hidden=(2048, 2048, 2048, 2048)),
    "compact": NetSizes(conv_channels=(16, 32, 64), conv_kernel=4, conv_strides=(4, 2, 2), image_feature=64,
                        actor_hidden=(256, 256), critic_hidden=(256, 256)),
}


def get_sizes(preset: str) -> NetSizes:
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; allowed: {', '.join(PRESETS)}")
    return PRESETS[preset]


def mlp(sizes: list[int], out: int, out_act: nn.Module | None = None, out_init: float | None = None,
        layer_norm: bool = False) -> nn.Sequential:
    """Linear-ReLU layers of `sizes` and a linear output of `out` units (LayerNorm before each ReLU
    with `layer_norm`)."""
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.LayerNorm(b), nn.ReLU()] if layer_norm else [nn.Linear(a, b), nn.ReLU()]
    last = nn.Linear(sizes[-1], out)
    if out_init is not None:
        nn.init.uniform_(last.weight, -out_init, out_init)
        nn.init.uniform_(last.bias, -out_init, out_init)
    layers.append(last)
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


class ImageEncoder(nn.Module):
    """uint8 (B, H, W, C) -> (B, feature): 4x4 stride-2 ReLU convolutions and a ReLU layer.

    Padding (kernel - stride) / 2 divides the side by the stride: 64 -> 32 -> 16 -> 8 -> 4 for the
    paper's four stride-2 layers. The image is used channels-last (faster on CPUs).
    """

    def __init__(self, image_shape: tuple[int, int, int], channels: tuple[int, ...], kernel: int,
                 strides: tuple[int, ...], feature: int):
        super().__init__()
        h, w, c = image_shape
        convs: list[nn.Module] = []
        for ch, stride in zip(channels, strides, strict=True):
            convs += [nn.Conv2d(c, ch, kernel, stride, padding=(kernel - stride) // 2), nn.ReLU()]
            c = ch
        self.convs = nn.Sequential(*convs)
        with torch.no_grad():
            n_flat = self.convs(torch.zeros(1, image_shape[2], h, w)).numel()
        self.fc = nn.Sequential(nn.Flatten(), nn.Linear(n_flat, feature), nn.ReLU())
        self.feature = feature
        self.convs.to(memory_format=torch.channels_last)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        # (B, H, W, C) uint8 -> float; the NCHW permutation of an NHWC tensor is channels-last already
        x = image.float().div_(IMAGE_SCALE).permute(0, 3, 1, 2)
        return self.fc(self.convs(x))


class _Inputs(nn.Module):
    """Scales and concatenates the vector inputs a network sees, encoding the image if it sees one."""

    def __init__(self, keys: tuple[str, ...], obs_shapes: dict[str, tuple[int, ...]], proprio_names, sizes: NetSizes):
        super().__init__()
        missing = [k for k in keys if k not in obs_shapes]
        if missing:
            raise ValueError(f"this agent needs observation keys {list(keys)}; missing {missing} "
                             f"(an image-based variant needs an env with image=True)")
        self.keys = keys
        self.encoder = None
        width = 0
        if "image" in keys:
            self.encoder = ImageEncoder(tuple(obs_shapes["image"]), sizes.conv_channels, sizes.conv_kernel,
                                        sizes.conv_strides, sizes.image_feature)
            width += sizes.image_feature
        if "proprio" in keys:
            n = obs_shapes["proprio"][0]
            names = proprio_names if proprio_names is not None and len(proprio_names) == n else None
            if names is None and n != 17:
                raise ValueError(f"proprio of size {n} needs its names for the fixed scales")
            self.register_buffer("proprio_scale", torch.as_tensor(proprio_scale(names)))
            width += n
        if "course" in keys:
            self.register_buffer("course_scale", torch.as_tensor(course_scale(obs_shapes["course"][0])))
            width += obs_shapes["course"][0]
        self.width = width

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        parts = []
        if self.encoder is not None:
            parts.append(self.encoder(obs["image"]))
        if "proprio" in self.keys:
            parts.append(obs["proprio"] / self.proprio_scale)
        if "course" in self.keys:
            parts.append(obs["course"] / self.course_scale)
        return torch.cat(parts, dim=-1)


ACTOR_KEYS = {"vision": ("image", "proprio"), "symmetric": ("image", "proprio"), "privileged": ("course", "proprio")}
CRITIC_KEYS = {"vision": ("course", "proprio"), "symmetric": ("image", "proprio"), "privileged": ("course", "proprio")}


def needed_keys(variant: str) -> tuple[str, ...]:
    """The observation keys the variant's networks read (what the replay must store)."""
    keys = set(ACTOR_KEYS[variant]) | set(CRITIC_KEYS[variant])
    return tuple(k for k in ("image", "proprio", "course") if k in keys)


class CourseHead(nn.Module):
    """An auxiliary head on an image actor's input features (image feature + scaled on-board values) that
    predicts the course points as the critic reads them (scaled per axis): its loss trains the image
    encoder to see the road ahead (`AgentConfig.aux_course_weight`). Not part of the policy."""

    def __init__(self, in_width: int, course_size: int, hidden: int = 256):
        super().__init__()
        self.net = mlp([in_width, hidden], course_size)
        self.register_buffer("course_scale", torch.as_tensor(course_scale(course_size)))

    def loss(self, features: torch.Tensor, course: torch.Tensor) -> torch.Tensor:
        """Mean squared error over the batch and the course vector's entries, in the scaled units."""
        d = self.net(features) - course / self.course_scale
        return (d * d).mean()


class Actor(nn.Module):
    """obs -> distribution over actions in [-1, 1]^2 (4 tanh-bounded outputs: location and scale)."""

    def __init__(self, variant: str, preset: str, obs_shapes, proprio_names=None, distribution: str = "truncated",
                 std_min: float = 0.02, std_max: float = 2.0):
        super().__init__()
        sizes = get_sizes(preset)
        self.inputs = _Inputs(ACTOR_KEYS[variant], obs_shapes, proprio_names, sizes)
        self.head = mlp([self.inputs.width, *sizes.actor_hidden], 2 * ACTION_DIM, out_init=3e-3)
        self.distribution, self.std_min, self.std_max = distribution, std_min, std_max

    def raw(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.head(self.inputs(obs))

    def raw_and_features(self, obs: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
        """(the head's raw outputs, the input features they were computed from), one encoder pass."""
        x = self.inputs(obs)
        return self.head(x), x

    def forward(self, obs: dict[str, torch.Tensor]):
        return head_to_distribution(self.raw(obs), self.distribution, self.std_min, self.std_max)


class QuantileCritic(nn.Module):
    """(obs, action) -> (B, n_quantiles) return quantiles (hidden: layer widths instead of the preset's)."""

    def __init__(self, variant: str, preset: str, obs_shapes, proprio_names=None, n_quantiles: int = 32,
                 value_scale: float = 1.0, layer_norm: bool = False, hidden: tuple[int, ...] | None = None):
        super().__init__()
        sizes = get_sizes(preset)
        self.inputs = _Inputs(CRITIC_KEYS[variant], obs_shapes, proprio_names, sizes)
        widths = tuple(hidden) if hidden is not None else sizes.critic_hidden
        self.head = mlp([self.inputs.width + ACTION_DIM, *widths], n_quantiles, layer_norm=layer_norm)
        self.value_scale = float(value_scale)

    def forward(self, obs: dict[str, torch.Tensor], action: torch.Tensor) -> torch.Tensor:
        z = self.head(torch.cat([self.inputs(obs), action], dim=-1))
        return z * self.value_scale if self.value_scale != 1.0 else z


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
