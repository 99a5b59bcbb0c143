"""The agent layer: QR-SAC networks, losses, the learner and the replay (docs/agent.md).

It knows observation dicts and action arrays, not tracks:

    from pixelracer.agent import AgentConfig, QRSAC, SequenceReplay
    cfg = AgentConfig.from_preset("compact", "vision")
    learner = QRSAC(cfg, {"image": (64, 64, 3), "proprio": (17,), "course": (531,)})
"""
from __future__ import annotations

from .config import DISTRIBUTIONS, PRESETS, VARIANTS, AgentConfig
from .networks import Actor, QuantileCritic, needed_keys
from .qrsac import QRSAC, Policy
from .replay import SequenceReplay, TransitionChunk, capacity_for_budget, check_fits, slot_bytes

__all__ = ["AgentConfig", "Actor", "DISTRIBUTIONS", "PRESETS", "Policy", "QRSAC", "QuantileCritic",
           "SequenceReplay", "TransitionChunk", "VARIANTS", "capacity_for_budget", "check_fits", "needed_keys",
           "slot_bytes"]
