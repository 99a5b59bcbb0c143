"""Atomic checkpoints: written to a temporary file in the run folder, then `os.replace`d.

A checkpoint (`last.pt`) holds the learner (networks, targets, optimisers), the counters, the
resolved config and what a policy needs on its own (agent config, observation shapes, proprio
names), so `pixelracer eval` needs nothing else.
"""
from __future__ import annotations

import json
import os

import torch


def atomic_torch_save(obj, path: str) -> None:
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def atomic_json(obj, path: str) -> None:
    tmp = f"{path}.tmp.{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=2, default=str)
        f.write("\n")
    os.replace(tmp, path)


def load_checkpoint(path: str, map_location="cpu") -> dict:
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no checkpoint at {path!r}")
    try:
        ck = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as exc:  # noqa: BLE001 - a truncated or foreign file
        raise ValueError(f"{path!r} is not a readable pixelracer checkpoint: {exc}") from exc
    if not isinstance(ck, dict) or "learner" not in ck or "agent_config" not in ck:
        raise ValueError(f"{path!r} is not a pixelracer checkpoint")
    return ck


WEIGHTS = ("average", "current")


def policy_from_checkpoint(path: str, device: str = "cpu", weights: str = "average"):
    """(Policy, checkpoint dict): the trained actor ready to drive.

    weights: `average` (the averaged actor, the policy the run's evaluations drove; the current actor
    when the run kept no average) or `current` (the actor as last trained). The policy's `weights`
    attribute says which one was loaded."""
    from ..agent import AgentConfig, Policy
    if weights not in WEIGHTS:
        raise ValueError(f"unknown weights {weights!r}; allowed: {', '.join(WEIGHTS)}")
    ck = load_checkpoint(path)
    cfg = AgentConfig(**{k: v for k, v in ck["agent_config"].items() if k in AgentConfig.__dataclass_fields__})
    pol = Policy(cfg, {k: tuple(v) for k, v in ck["obs_shapes"].items()}, ck.get("proprio_names"), device)
    use_avg = weights == "average" and "avg_actor" in ck["learner"]
    pol.load_weights(ck["learner"]["avg_actor" if use_avg else "actor"])
    pol.weights = "average" if use_avg else "current"
    return pol, ck


def env_config_from_checkpoint(ck: dict):
    """The `EnvConfig` a checkpoint was trained with (its saved env_config, types restored)."""
    from ..env import EnvConfig
    from ..env.reward import RewardConfig
    env_d = dict(ck["env_config"])
    reward = env_d.pop("reward", None)
    if isinstance(reward, dict):
        env_d["reward"] = RewardConfig(**reward)
    if isinstance(env_d.get("latency_frames"), list):
        env_d["latency_frames"] = tuple(env_d["latency_frames"])
    return EnvConfig(**env_d)


POLICY_KEYS = ("actor", "avg_actor")
CRITIC_STATE_KEYS = ("critics", "target_critics")


def policy_payload(ck: dict, with_critics: bool = False, source: str | None = None) -> dict:
    """The policy-only part of a checkpoint dict `ck`: the actor and the averaged actor (and, with
    `with_critics`, the critics and target critics: a teacher file), the agent config, observation
    shapes, proprio names, env config, resolved run config and the run's counters with its last
    evaluation; no optimisers or replay. `source`: the file it came from, recorded as `exported_from`."""
    keys = POLICY_KEYS + (CRITIC_STATE_KEYS if with_critics else ())
    if with_critics and not all(k in ck["learner"] for k in CRITIC_STATE_KEYS):
        raise ValueError(f"{source or 'the checkpoint'!r} holds no critics (a policy-only export?): export a "
                         f"training checkpoint (last.pt, best.pt) to keep them")
    learner = {k: v for k, v in ck["learner"].items() if k in keys}
    state = dict(ck.get("train_state", {}))
    history = state.pop("history", [])
    state["last_eval"] = history[-1] if history else None
    return {"learner": learner, "agent_config": ck["agent_config"], "obs_shapes": ck["obs_shapes"],
            "proprio_names": ck.get("proprio_names"), "env_config": ck["env_config"],
            "config": ck.get("config"), "train_state": state, "reason": "teacher" if with_critics else "policy",
            "exported_from": os.path.abspath(source) if source else None}


def export_policy(checkpoint: str, out: str, with_critics: bool = False) -> dict:
    """Write a policy-only copy of `checkpoint` to `out` (atomically, `policy_payload`): the actor and
    the averaged actor, with the agent config, observation shapes, proprio names, env config, resolved
    run config and the run's counters, but no critics, optimisers or replay. `pixelracer eval`, `video`
    and the analysis commands load it like any checkpoint. with_critics: keep the critics and target
    critics too (a teacher file: `pixelracer train --teacher FILE` starts a student's critics from
    them). Returns a summary (sizes, what was kept)."""
    return _write_policy(policy_payload(load_checkpoint(checkpoint), with_critics, source=checkpoint), out)


def _write_policy(payload: dict, out: str) -> dict:
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    atomic_torch_save(payload, out)
    state = payload["train_state"]
    return {"checkpoint": out, "bytes": os.path.getsize(out), "kept": sorted(payload["learner"]),
            "grad_steps": state.get("grad_steps"), "epoch": state.get("epoch")}


# What must agree between checkpoints for their weights to be averaged: the same network and the same task.
_SAME_FOR_AVERAGE = ("agent_config", "obs_shapes", "proprio_names", "env_config")


def average_policies(checkpoints: list[str], out: str) -> dict:
    """Write the weight average of several policies of one run to `out` (a policy-only file, atomically).

    The actor is the element-wise mean of the checkpoints' actors and the averaged actor the mean of
    their averaged actors (each checkpoint counts once), so the file drives a policy between them, as
    stochastic weight averaging does (Izmailov et al. 2018). Meant for the policies one run kept a few
    thousand steps apart (OUT/policies/step_N.pt); every checkpoint must have the same agent config,
    observation shapes, proprio names and env config. The rest (run config, counters) is the last
    checkpoint's, and `averaged_from` lists the sources. Returns a summary like `export_policy`."""
    if len(checkpoints) < 2:
        raise ValueError(f"averaging needs two checkpoints or more, got {len(checkpoints)}")
    cks = [load_checkpoint(p) for p in checkpoints]
    first = cks[0]
    for path, ck in zip(checkpoints[1:], cks[1:]):
        for key in _SAME_FOR_AVERAGE:
            if ck.get(key) != first.get(key):
                raise ValueError(f"{path!r} differs from {checkpoints[0]!r} in its {key}: only policies of the "
                                 f"same network and task can be averaged")
    payload = policy_payload(cks[-1], source=checkpoints[-1])
    for name in POLICY_KEYS:
        states = [ck["learner"].get(name, ck["learner"]["actor"]) for ck in cks]
        payload["learner"][name] = _mean_state(states, name, checkpoints)
    payload["averaged_from"] = [os.path.abspath(p) for p in checkpoints]
    payload["exported_from"] = None
    return {**_write_policy(payload, out), "averaged_from": payload["averaged_from"],
            "averaged_grad_steps": [ck.get("train_state", {}).get("grad_steps") for ck in cks]}


def _mean_state(states: list[dict], name: str, paths: list[str]) -> dict:
    keys = list(states[0])
    for path, st in zip(paths[1:], states[1:]):
        if list(st) != keys or any(st[k].shape != states[0][k].shape for k in keys):
            raise ValueError(f"{path!r}: its {name} weights do not have the layout of {paths[0]!r}'s")
    mean = {}
    for k in keys:
        if states[0][k].is_floating_point():
            mean[k] = torch.stack([st[k].float() for st in states]).mean(0).to(states[0][k].dtype)
        else:  # integer buffers (none in today's networks) are the last checkpoint's
            mean[k] = states[-1][k].clone()
    return mean


KEPT_POLICIES_DIR = "policies"


def keep_policy(out: str, ck: dict) -> str:
    """Write `ck`'s policy with its critics (`policy_payload`, a teacher file) to
    OUT/policies/step_<grad steps>.pt, atomically; returns the path (--keep-policies-every)."""
    steps = int(ck["train_state"]["grad_steps"])
    path = os.path.join(out, KEPT_POLICIES_DIR, f"step_{steps}.pt")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    atomic_torch_save(policy_payload(ck, with_critics=True, source=os.path.join(out, "last.pt")), path)
    return path
