"""Shared pieces of the analysis tests: a toy actor with a known answer and a tiny vision checkpoint."""
from __future__ import annotations

import os

import torch
from torch import nn

OVAL = dict(scenario=None, track="oval", car="alfa_romeo_4c", tyre="sport_medium", condition="day_clear")


class _Dist:
    """What a pixelracer actor returns, as far as the analysis reads it: a distribution with `.mode`."""

    def __init__(self, mode: torch.Tensor):
        self.mode = mode


class QuadrantActor(nn.Module):
    """An actor whose actions depend only on one quadrant of the 64x64 image.

    The image outside `quadrant` (rows, cols slices) is multiplied by 0 before three ReLU
    convolutions (64 -> 16 -> 8 -> 4, like the compact preset) with positive weights; steering is a
    positive, pedal a negative function of the features (`pedal_sign`), through tanh.
    """

    def __init__(self, quadrant: tuple[slice, slice] = (slice(0, 32), slice(0, 32)), pedal_sign: float = -1.0):
        super().__init__()
        torch.manual_seed(0)
        self.quadrant = quadrant
        self.convs = nn.Sequential(nn.Conv2d(3, 8, 4, 4), nn.ReLU(), nn.Conv2d(8, 8, 4, 2, 1), nn.ReLU(),
                                   nn.Conv2d(8, 8, 4, 2, 1), nn.ReLU())
        self.head = nn.Linear(8 * 4 * 4, 2)
        with torch.no_grad():
            for m in (*self.convs, self.head):
                if isinstance(m, (nn.Conv2d, nn.Linear)):
                    m.weight.abs_()
                    m.bias.zero_()
            self.head.weight[1].mul_(pedal_sign)

    def forward(self, obs: dict) -> _Dist:
        x = obs["image"].float().permute(0, 3, 1, 2) / 255.0
        mask = torch.zeros_like(x)
        mask[:, :, self.quadrant[0], self.quadrant[1]] = 1.0
        f = self.convs(x * mask).flatten(1)
        return _Dist(torch.tanh(0.05 * self.head(f)) + 0.0 * obs["proprio"].sum(1, keepdim=True))


def train_tiny_vision(out: str) -> str:
    """A tiny vision checkpoint on the oval (a few seconds): its last.pt."""
    from pixelracer.train import TrainConfig, train
    train(TrainConfig(**OVAL, agent="vision", epochs=1, grad_steps_per_epoch=30, warmup_steps=300, num_envs=2,
                      batch_size=32, eval_laps=0, threads=1, progress=False, out=out))
    return os.path.join(out, "last.pt")


def train_tiny_privileged(out: str) -> str:
    """A tiny privileged checkpoint (its policy reads course points, no image): its last.pt."""
    from pixelracer.train import TrainConfig, train
    train(TrainConfig(**OVAL, agent="privileged", epochs=1, grad_steps_per_epoch=12, warmup_steps=64, num_envs=4,
                      chunk_steps=4, batch_size=16, replay_capacity=4000, eval_laps=0, threads=1, progress=False,
                      out=out))
    return os.path.join(out, "last.pt")
