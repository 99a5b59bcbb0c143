"""Ray workers of distributed training (docs/distributed.md): rollout workers and evaluation workers.

Both are plain classes (usable, and tested, without Ray); `rollout_actor_class` / `eval_actor_class`
wrap them as Ray actors. A rollout worker owns a vector env, a CPU copy of the policy and a
`Collector`; each `collect` call receives the learner's latest weights as a *nested* object-store
reference (`[ref]`, so Ray does not fetch it unless the version changed) and returns a
`TransitionChunk` (plain numpy; images stay uint8) tagged with the policy version that produced
every transition in it (weights only change between chunks).
"""
from __future__ import annotations

import os
import time


def _quiet_torch() -> None:
    """One torch thread per worker process (workers are many; the cores are shared)."""
    import torch
    threads = int(os.environ.get("PIXELRACER_WORKER_THREADS", "1"))
    torch.set_num_threads(max(1, threads))
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass  # already set in this process


def _resolve(weights_box):
    """`[ref]` -> the weights (fetched from the object store); a plain dict passes through."""
    if isinstance(weights_box, (list, tuple)):
        item = weights_box[0]
        try:
            import ray
            if isinstance(item, ray.ObjectRef):
                return ray.get(item)
        except ImportError:
            pass
        return item
    return weights_box


class RolloutWorker:
    """Steps `num_envs` cars with the policy it was last given; streams `stream_offset ...` of the replay."""

    def __init__(self, env_config, agent_config, num_envs: int, stream_offset: int, seed: int,
                 worker_index: int = 0, incarnation: int = 0):
        _quiet_torch()
        from ..agent import Policy, needed_keys
        from ..env import RacingVectorEnv
        from .collector import Collector
        from .starts import attach_line_starts
        self.index, self.incarnation = int(worker_index), int(incarnation)
        self.env = RacingVectorEnv(int(num_envs), env_config)
        attach_line_starts(self.env, env_config)
        space = self.env.single_observation_space
        obs_shapes = {k: tuple(space[k].shape) for k in space.spaces}
        keys = needed_keys(agent_config.variant)
        self.policy = Policy(agent_config, obs_shapes, list(self.env.proprio_names), "cpu", seed=seed + 1)
        self.collector = Collector(self.env, self.policy, keys, stream_offset=stream_offset, seed=seed)
        # warm up here, not in the first chunk: the first reset (numba kernels, the first render) and a forward pass
        self.collector._reset()
        self.policy.act(self.collector.obs, deterministic=True)
        self.version = -1              # the policy version currently loaded (-1: none yet)
        self.weight_loads = 0

    def ping(self) -> dict:
        return {"index": self.index, "incarnation": self.incarnation, "pid": os.getpid(),
                "node": _node_ip(), "streams": [int(s) for s in self.collector.stream_ids]}

    def collect(self, weights_box, version: int, steps: int, random_actions: bool = False) -> dict:
        """Load the weights if `version` is new, collect `steps` steps of every car, return the chunk."""
        t0 = time.perf_counter()
        if version != self.version and weights_box is not None:
            self.collector.set_weights(_resolve(weights_box))
            self.version = int(version)
            self.weight_loads += 1
        t1 = time.perf_counter()
        chunk = self.collector.collect(int(steps), random_actions=bool(random_actions))
        t2 = time.perf_counter()
        # every transition of the chunk was produced by this version (weights change only between chunks)
        chunk.policy_version = self.version
        return {"chunk": chunk, "version": self.version, "random": bool(random_actions), "worker": self.index,
                "incarnation": self.incarnation, "collect_s": t2 - t1, "load_s": t1 - t0,
                "env_steps": chunk.num_steps}


class EvalWorker:
    """Runs the flying-lap protocol (`pixelracer.train.evaluate.flying_laps`) on given weights."""

    def __init__(self, env_config, agent_config, obs_shapes, proprio_names, worker_index: int = 0):
        _quiet_torch()
        from ..agent import Policy
        self.env_config = env_config
        self.index = int(worker_index)
        self.policy = Policy(agent_config, {k: tuple(v) for k, v in obs_shapes.items()}, proprio_names, "cpu")

    def ping(self) -> dict:
        return {"index": self.index, "pid": os.getpid(), "node": _node_ip()}

    def evaluate(self, weights_box, version: int, laps: int, max_lap_s: float) -> dict:
        from .evaluate import flying_laps
        t0 = time.perf_counter()
        self.policy.load_weights(_resolve(weights_box))
        res = flying_laps(self.env_config, self.policy.driver(deterministic=True), int(laps), float(max_lap_s))
        res["policy_version"] = int(version)
        res["eval_seconds"] = time.perf_counter() - t0
        return res


def _node_ip() -> str | None:
    try:
        import ray
        return ray.util.get_node_ip_address() if ray.is_initialized() else None
    except Exception:  # noqa: BLE001 - informational only
        return None


def rollout_actor_class(num_cpus: float = 1.0):
    import ray
    return ray.remote(num_cpus=num_cpus, max_restarts=0, max_task_retries=0)(RolloutWorker)


def eval_actor_class(num_cpus: float = 1.0):
    import ray
    return ray.remote(num_cpus=num_cpus, max_restarts=0, max_task_retries=0)(EvalWorker)
