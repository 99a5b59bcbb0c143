"""The training layer: the loop, collection, evaluation, logging and checkpoints (docs/training.md).

    from pixelracer.train import TrainConfig, train
    train(TrainConfig(scenario="monza", agent="privileged", hours=2, out="runs/priv"))
"""
from __future__ import annotations

from .checkpoint import load_checkpoint, policy_from_checkpoint
from .collector import Collector
from .config import TrainConfig
from .evaluate import fixed_horizon_return, flying_laps, reference_times
from .loop import train

__all__ = ["Collector", "TrainConfig", "fixed_horizon_return", "flying_laps", "load_checkpoint",
           "policy_from_checkpoint", "reference_times", "train"]
