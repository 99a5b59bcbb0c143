"""Distributed training on Ray (docs/distributed.md): rollout workers, one learner, evaluation workers.

    pixelracer train ... --workers 4                    # a local Ray instance, asynchronous
    pixelracer train ... --workers 4 --sync             # synchronous (collect from all, then learn)
    pixelracer train ... --workers 40 --ray-address auto   # join a running cluster

The learner (this process; the GPU with `--device cuda`) owns the QR-SAC networks and the replay.
Each rollout worker (`workers.RolloutWorker`, a Ray actor) steps its own vector env of `--num-envs`
cars with a CPU copy of the policy and returns `TransitionChunk`s; worker i writes replay streams
`i * num_envs ... (i + 1) * num_envs - 1`. The learner publishes its actor's weights with one
`ray.put` every `--publish-every` gradient steps; the policy version is the learner's gradient-step
count when the weights were taken, each chunk carries the version that produced all of its
transitions, and the weight lag (learner version at arrival minus chunk version, in gradient steps)
is logged. Evaluation workers run the flying-lap protocol on the weights of each epoch's end while
collection and learning go on.

Asynchronous mode (default): each worker has one collect call in flight; `ray.wait` hands over
whatever has arrived, the chunk goes into the replay and the worker is sent off again at once with
the latest weights; between arrivals the learner takes gradient steps. The update-to-data ratio
(`--utd`) is kept as in the single-process loop (a gradient step needs its share of data), and
collection may run at most two rounds of chunks ahead of the learner: beyond that a worker whose
chunk arrived waits ('parked') until the learner catches up.

Synchronous mode (`--sync`): every worker collects one chunk with the same weights, the chunks go in
in worker order, the learner takes its gradient steps, publishes, and again (the weight lag is 0).

Faults: a collect (or evaluate) call that fails because its worker died (`RayActorError`) or raised
(`RayTaskError`) gets its worker killed and replaced by a new actor with the current weights; its
first chunk is marked fresh, so the replay cuts those streams and keeps everything already stored.
Restarts are counted (`workers/restarts`, the summary and the checkpoint). Ctrl-C or SIGTERM: the
loop ends at its next check (`StopRequest`), then a checkpoint, every actor killed, and the local Ray
instance (when this run started it) shut down.
"""
from __future__ import annotations

import collections
import logging
import math
import os
import signal
import statistics
import sys
import threading
import time

import numpy as np
import torch

from ..agent import QRSAC, SequenceReplay, capacity_for_budget, check_fits, needed_keys
from ..agent.replay import obs_specs_from_space
from .checkpoint import atomic_json, atomic_torch_save, keep_policy, load_checkpoint
from .config import TrainConfig
from .loop import (_epoch_line, _progress, _Writer, end_of_epoch, learning_starts, prepare_run_folder, progress_budget,
                   progress_position, record_eval)
from .workers import eval_actor_class, rollout_actor_class

log = logging.getLogger("pixelracer.train.distributed")

MAX_RESTARTS = 50           # per run: beyond this a failing worker is an error, not a fault
START_TIMEOUT_S = 300.0     # actors that cannot be placed (too few CPUs in the cluster) fail after this
EVAL_DRAIN_TIMEOUT_S = 900.0


def _warn(msg: str) -> None:
    log.warning(msg)          # without logging configured, Python's last-resort handler prints it to stderr


class StopRequest:
    """Ctrl-C (SIGINT) and SIGTERM inside the block as a request to stop, not an exception.

    The handler only records the first signal; the training loop sees it at its next check and ends
    as it would at its budget. A KeyboardInterrupt raised at an arbitrary point could unwind through
    Ray's own code (a `ray.wait` or `ray.put` half done) and leave the shutdown waiting; and Ray's
    driver replaces SIGTERM's handler with one that exits without a checkpoint. Main thread only
    (elsewhere the block changes nothing)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signal: str | None = None          # the name of the first signal received, if any
        self._old: dict = {}

    @property
    def active(self) -> bool:
        return bool(self._old)

    def _record(self, signum, frame) -> None:
        if self.signal is None:
            self.signal = signal.Signals(signum).name
            sys.stderr.write(f"\n{self.signal}: stopping training (checkpoint, then the workers shut down)\n")

    def __enter__(self) -> "StopRequest":
        if threading.current_thread() is threading.main_thread():
            self._old = {sig: signal.signal(sig, self._record) for sig in self.SIGNALS}
        return self

    def __exit__(self, *exc) -> bool:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}
        return False


def init_ray(cfg: TrainConfig) -> bool:
    """Start a local Ray instance, or join `cfg.ray_address`; returns whether this call started Ray
    (then `ray.shutdown()` is ours to call). An already initialised Ray is used as it is."""
    import ray
    if ray.is_initialized():
        return False
    kw = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
    if cfg.ray_address:
        ray.init(address=cfg.ray_address, **kw)
    else:
        cores = os.cpu_count() or 1
        need = math.ceil(cfg.worker_cpus * (cfg.workers + max(cfg.eval_workers, 0)))
        ray.init(num_cpus=max(cores, need), **kw)
    return True


class DistributedTrainer:
    """The learner side of a distributed run. `callback(trainer)` (optional) is called once per loop
    iteration (monitoring and fault-injection tests: `trainer.rollout_actors`, `trainer.state`)."""

    def __init__(self, cfg: TrainConfig, callback=None):
        if cfg.workers < 1:
            raise ValueError("distributed training needs --workers >= 1 (0 is the single-process loop)")
        self.cfg = cfg
        self.callback = callback
        self.rollout_actors: list = []
        self.eval_actors: list = []
        self.incarnation: list[int] = []

    # ------------------------------------------------------------------ setup
    def _setup(self) -> None:
        cfg = self.cfg
        self.last_path = prepare_run_folder(cfg)
        torch.set_num_threads(cfg.torch_threads())
        if cfg.device.startswith("cuda") and not torch.cuda.is_available():
            raise ValueError("--device cuda: no CUDA device is available to torch (a CPU build, or no GPU)")
        self.agent_cfg = cfg.agent_config()
        self.env_cfg = cfg.env_config()
        from ..env import RacingVectorEnv
        probe = RacingVectorEnv(1, self.env_cfg)      # the spaces only (and the numba cache, for the workers)
        space = probe.single_observation_space
        self.keys = needed_keys(self.agent_cfg.variant)
        specs = obs_specs_from_space(space, self.keys)
        self.num_streams = cfg.workers * cfg.num_envs
        capacity = cfg.replay_capacity or capacity_for_budget(cfg.replay_gb, specs)
        check_fits(capacity, specs)
        self.obs_shapes = {k: tuple(space[k].shape) for k in space.spaces}
        self.proprio_names = list(probe.proprio_names)
        del probe
        self.learner = QRSAC(self.agent_cfg, self.obs_shapes, self.proprio_names, device=cfg.device, seed=cfg.seed)
        self.replay = SequenceReplay(self.num_streams, specs, capacity, self.agent_cfg.n_step, self.agent_cfg.gamma,
                                     seed=cfg.seed, check_memory=False)
        self.state = {"env_steps": 0, "grad_steps": 0, "epoch": 0, "wall_s": 0.0, "history": [],
                      "worker_restarts": 0, "eval_restarts": 0}
        replay_restored = False
        if cfg.resume:
            ck = load_checkpoint(self.last_path, map_location=cfg.device)
            self.learner.load_state_dict(ck["learner"])
            self.state.update(ck["train_state"])
            self.state.setdefault("worker_restarts", 0)
            self.state.setdefault("eval_restarts", 0)
            rp = os.path.join(cfg.out, "replay.npz")
            if os.path.isfile(rp):
                self.replay.load(rp)
                replay_restored = True
        self.min_replay = learning_starts(self.agent_cfg.batch_size, self.replay.capacity, cfg.warmup_steps,
                                          cfg.resume and not replay_restored)
        resolved = cfg.resolved()
        resolved["replay"] = {"capacity": self.replay.capacity, "gb": self.replay.nbytes() / 1e9,
                              "streams": self.replay.S}
        resolved["parameters"] = self.learner.parameter_counts()
        resolved["distributed"] = {"mode": "sync" if cfg.sync else "async", "workers": cfg.workers,
                                   "eval_workers": cfg.eval_workers, "cars_per_worker": cfg.num_envs,
                                   "publish_every": cfg.publish_every, "ray_address": cfg.ray_address}
        self.resolved = resolved
        os.makedirs(cfg.out, exist_ok=True)         # only now: everything above has been checked
        atomic_json(resolved, os.path.join(cfg.out, "config.json"))
        self.writer = _Writer(os.path.join(cfg.out, "tb"))

    # ------------------------------------------------------------------ actors
    def _new_rollout(self, slot: int):
        cfg = self.cfg
        cls = rollout_actor_class(cfg.worker_cpus)
        seed = cfg.seed + 1000 * (slot + 1) + 7 * self.incarnation[slot]
        return cls.options(scheduling_strategy="SPREAD").remote(
            self.env_cfg, self.agent_cfg, cfg.num_envs, slot * cfg.num_envs, seed, slot, self.incarnation[slot])

    def _new_eval(self, slot: int):
        cls = eval_actor_class(self.cfg.worker_cpus)
        return cls.options(scheduling_strategy="SPREAD").remote(
            self.env_cfg, self.agent_cfg, self.obs_shapes, self.proprio_names, slot)

    def _start_actors(self) -> None:
        import ray
        cfg = self.cfg
        self.incarnation = [0] * cfg.workers
        self.rollout_actors = [self._new_rollout(i) for i in range(cfg.workers)]
        n_eval = cfg.eval_workers if cfg.eval_laps > 0 else 0
        self.eval_actors = [self._new_eval(i) for i in range(n_eval)]
        pings = [a.ping.remote() for a in self.rollout_actors + self.eval_actors]
        ready, pending = ray.wait(pings, num_returns=len(pings), timeout=START_TIMEOUT_S)
        if pending:
            res = ray.cluster_resources()
            raise RuntimeError(
                f"{len(pending)} of {len(pings)} Ray workers did not start within {START_TIMEOUT_S:.0f} s: the "
                f"cluster offers {res.get('CPU', 0):g} CPUs and the workers ask for "
                f"{cfg.worker_cpus * len(pings):g} (lower --worker-cpus or --workers, or add machines)")
        self.worker_info = ray.get(ready)

    def _kill(self, actor) -> None:
        import ray
        try:
            ray.kill(actor, no_restart=True)
        except Exception:  # noqa: BLE001 - already gone
            pass

    def _restart_rollout(self, slot: int, exc: BaseException) -> None:
        self.state["worker_restarts"] += 1
        self.restarts_this_run += 1
        if self.restarts_this_run > MAX_RESTARTS:
            raise RuntimeError(f"rollout workers failed {self.restarts_this_run} times in this run; "
                               f"giving up (last error: {exc})") from exc
        _warn(f"rollout worker {slot} failed ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); "
              f"restarting it with the current weights (restart {self.state['worker_restarts']})")
        self._kill(self.rollout_actors[slot])
        self.incarnation[slot] += 1
        self.rollout_actors[slot] = self._new_rollout(slot)
        self.writer.scalar("workers/restarts", self.state["worker_restarts"], self.state["grad_steps"])

    def _restart_eval(self, slot: int, exc: BaseException) -> None:
        self.state["eval_restarts"] += 1
        self.restarts_this_run += 1
        if self.restarts_this_run > MAX_RESTARTS:
            raise RuntimeError(f"workers failed {self.restarts_this_run} times in this run; giving up") from exc
        _warn(f"evaluation worker {slot} failed ({type(exc).__name__}); restarting it")
        self._kill(self.eval_actors[slot])
        self.eval_actors[slot] = self._new_eval(slot)
        self.writer.scalar("workers/eval_restarts", self.state["eval_restarts"], self.state["grad_steps"])

    # ------------------------------------------------------------------ weights
    def _publish(self) -> None:
        import ray
        # the previous ref is dropped here: the object is freed once no in-flight call holds it
        self.weights_ref = ray.put(self.learner.policy_weights())
        self.version = self.state["grad_steps"]
        self.publishes += 1

    # ------------------------------------------------------------------ collection
    def _submit(self, slot: int) -> None:
        warm = self.state["env_steps"] < self.cfg.warmup_steps
        # nested in a list: Ray passes the reference, the worker fetches it only for a new version
        ref = self.rollout_actors[slot].collect.remote([self.weights_ref], self.version, self.cfg.chunk_steps, warm)
        self.inflight[ref] = slot

    def _receive(self, ref):
        """(slot, result), or (slot, None) when the worker failed (it is restarted; resubmit the slot)."""
        import ray
        slot = self.inflight.pop(ref)
        try:
            res = ray.get(ref)
        except ray.exceptions.RayError as exc:
            self._restart_rollout(slot, exc)
            return slot, None
        return slot, res

    def _ingest(self, res: dict) -> None:
        cfg, st = self.cfg, self.state
        chunk = res["chunk"]
        self.replay.add_chunk(chunk)
        n = chunk.num_steps
        st["env_steps"] += n
        self.run_env_steps += n
        self.win_collect_s += res["collect_s"]
        self.total_collect_s += res["collect_s"]
        self.win_worker_steps += n
        for ret, ln in zip(chunk.episode_returns, chunk.episode_lengths):
            self.writer.scalar("collect/episode_return", ret, st["env_steps"])
            self.writer.scalar("collect/episode_length", ln, st["env_steps"])
        if not res["random"]:
            lag = st["grad_steps"] - int(res["version"])
            self.lags.append(lag)
            self.win_lags.append(lag)
            if len(self.replay) >= self.min_replay:
                self.grad_debt += cfg.utd * n

    # ------------------------------------------------------------------ learning
    def _learn_one(self) -> bool:
        """One gradient step; returns True when it ended the epoch."""
        cfg, st = self.cfg, self.state
        self.grad_debt -= 1.0
        if self.first_grad_t is None:
            self.first_grad_t = time.perf_counter()
        self.learner.set_lr_scale(cfg.lr_scale((time.perf_counter() - self.start_wall) / 3600.0, st["grad_steps"]))
        m = self.learner.update(self.replay.sample(self.agent_cfg.batch_size))
        st["grad_steps"] += 1
        self.run_grad_steps += 1
        self.epoch_grad += 1
        for k, v in m.items():
            self.metrics_acc.setdefault(k, []).append(v)
        if st["grad_steps"] % cfg.log_every == 0:
            self._log_window()
        return self.epoch_grad >= cfg.epoch_steps

    def _log_window(self) -> None:
        st, w = self.state, self.writer
        now = time.perf_counter()
        dt = max(now - self.t_window, 1e-9)
        step = st["grad_steps"]
        for k, v in self.metrics_acc.items():
            w.scalar(f"learner/{k}", float(np.mean(v)), step)
        w.scalar("speed/env_steps_per_s", (st["env_steps"] - self.env_window) / dt, step)
        w.scalar("speed/grad_steps_per_s", (st["grad_steps"] - self.grad_window) / dt, step)
        if self.win_collect_s > 0:
            w.scalar("speed/worker_env_steps_per_s", self.win_worker_steps / self.win_collect_s, step)
        w.scalar("collect/env_steps", st["env_steps"], step)
        if self.win_lags:
            w.scalar("workers/weight_lag", float(np.mean(self.win_lags)), step)
            w.scalar("workers/weight_lag_median", float(np.median(self.win_lags)), step)
            w.scalar("workers/weight_lag_max", float(np.max(self.win_lags)), step)
        w.scalar("workers/restarts", st["worker_restarts"], step)
        w.scalar("workers/parked", len(self.parked), step)
        w.scalar("workers/publishes", self.publishes, step)
        self.metrics_acc = {}
        self.win_lags = []
        self.win_collect_s = 0.0
        self.win_worker_steps = 0
        self.t_window, self.env_window, self.grad_window = now, st["env_steps"], st["grad_steps"]

    # ------------------------------------------------------------------ epochs and evaluation
    def _end_epoch(self) -> None:
        st = self.state
        self.epoch_grad = 0
        st["epoch"] += 1
        st["wall_s"] = time.perf_counter() - self.start_wall
        if self.cfg.eval_laps > 0 and not self.eval_actors:
            # no evaluation workers: evaluate here, blocking (like the single-process loop)
            entry = end_of_epoch(self.cfg, self.env_cfg, self.learner, st, self.writer)
            st["history"].append(entry)
            self._say(_epoch_line(entry))
        else:
            entry = {"epoch": st["epoch"], "env_steps": st["env_steps"], "grad_steps": st["grad_steps"],
                     "wall_s": round(st["wall_s"], 1)}
            st["history"].append(entry)
            if self.cfg.eval_laps > 0:
                self._publish()                       # the epoch-end weights, for the evaluation
                import ray
                eval_ref = (ray.put(self.learner.policy_weights(average=True)) if self.learner.avg_actor is not None
                            else self.weights_ref)       # the averaged actor is the evaluated policy
                self._request_eval(len(st["history"]) - 1, eval_ref, self.version)
            else:
                self._say(_epoch_line(entry))
            self.writer.flush()
        # a Ctrl-C here only flags a stop (StopRequest): the checkpoint is written whole
        self._checkpoint("epoch")
        if self.cfg.keeps_policy_at(st["grad_steps"], self.cfg.epoch_steps):
            keep_policy(self.cfg.out, self._payload("kept"))

    def _request_eval(self, index: int, wref, version: int) -> None:
        busy = set(self.eval_inflight.values())
        free = [i for i in range(len(self.eval_actors)) if i not in busy]
        if not free:
            if self.eval_queued is not None:
                self.state["history"][self.eval_queued[0]]["eval_skipped"] = "evaluation workers busy"
            self.eval_queued = (index, wref, version)
            return
        slot = free[0]
        ref = self.eval_actors[slot].evaluate.remote([wref], version, self.cfg.eval_laps, self.cfg.eval_max_lap_s)
        self.eval_inflight[ref] = slot
        self.eval_jobs[ref] = (index, wref, version)

    def _poll_evals(self, timeout: float = 0.0) -> None:
        import ray
        if not self.eval_inflight:
            return
        ready, _ = ray.wait(list(self.eval_inflight), num_returns=len(self.eval_inflight), timeout=timeout)
        for ref in ready:
            slot = self.eval_inflight.pop(ref)
            index, wref, version = self.eval_jobs.pop(ref)
            try:
                res = ray.get(ref)
            except ray.exceptions.RayError as exc:
                self._restart_eval(slot, exc)
                self._request_eval(index, wref, version)
                continue
            self._record_eval(index, res)
        if self.eval_queued is not None and len(self.eval_inflight) < len(self.eval_actors):
            q, self.eval_queued = self.eval_queued, None
            self._request_eval(*q)

    def _record_eval(self, index: int, res: dict) -> None:
        entry = self.state["history"][index]
        record_eval(entry, res, self.writer, entry["env_steps"], int(entry["wall_s"]))
        self.writer.flush()
        self._say(_epoch_line(entry))

    def _drain_evals(self) -> None:
        deadline = time.perf_counter() + EVAL_DRAIN_TIMEOUT_S
        while (self.eval_inflight or self.eval_queued is not None) and time.perf_counter() < deadline:
            self._poll_evals(timeout=1.0)

    # ------------------------------------------------------------------ bookkeeping
    def _say(self, line: str) -> None:
        if self.bar is not None:
            self.bar.write(line)

    def _payload(self, reason: str) -> dict:
        return {"learner": self.learner.state_dict(), "train_state": self.state, "config": self.resolved,
                "agent_config": self.agent_cfg.to_dict(), "obs_shapes": self.obs_shapes,
                "proprio_names": self.proprio_names, "env_config": self.env_cfg.to_dict(), "reason": reason}

    def _checkpoint(self, reason: str) -> None:
        cfg = self.cfg
        atomic_torch_save(self._payload(reason), self.last_path)
        if cfg.save_replay:
            self.replay.save(os.path.join(cfg.out, "replay.npz"))
        atomic_json(dict(self.state), os.path.join(cfg.out, "history.json"))

    def _done(self) -> bool:
        cfg = self.cfg
        if self.stop.signal is not None:
            return True
        if cfg.epochs and self.state["epoch"] >= cfg.epochs:
            return True
        return self.budget_s is not None and time.perf_counter() - self.start_wall >= self.budget_s

    def _tick(self) -> None:
        if self.callback is not None:
            self.callback(self)
        now = time.perf_counter()
        if self.bar is not None and now - self._last_bar >= 0.5:
            self._last_bar = now
            st = self.state
            self.bar.update(progress_position(self.bar_unit, now - self.start_wall, st["grad_steps"]) - self.bar.n)
            self.bar.set_postfix(epoch=st["epoch"], env=st["env_steps"], grad=st["grad_steps"],
                                 lag=(int(np.median(self.lags)) if self.lags else None),
                                 restarts=st["worker_restarts"], refresh=False)
            self.bar.refresh()

    # ------------------------------------------------------------------ the two modes
    def _loop_async(self) -> None:
        import ray
        cfg = self.cfg
        cap = 2.0 * cfg.utd * cfg.workers * cfg.num_envs * cfg.chunk_steps   # grad steps of two rounds
        for slot in range(cfg.workers):
            self._submit(slot)
        while not self._done():
            self._tick()
            self._poll_evals()
            if self.inflight:
                learnable = self.grad_debt >= 1.0
                if learnable:
                    ready, _ = ray.wait(list(self.inflight), num_returns=len(self.inflight), timeout=0)
                else:
                    ready, _ = ray.wait(list(self.inflight), num_returns=1, timeout=0.5)
                for ref in ready:
                    slot, res = self._receive(ref)
                    if res is not None:
                        self._ingest(res)
                    if res is None or self.grad_debt <= cap:
                        self._submit(slot)
                    else:
                        self.parked.append(slot)
                del ready
            if self.grad_debt >= 1.0:
                end = self._learn_one()
                if self.state["grad_steps"] - self.version >= cfg.publish_every:
                    self._publish()
                if end:
                    self._end_epoch()
            if self.parked and (self.grad_debt <= cap or not self.inflight and self.grad_debt < 1.0):
                for slot in self.parked:
                    self._submit(slot)
                self.parked = []

    def _loop_sync(self) -> None:
        import ray
        cfg = self.cfg
        while not self._done():
            self._tick()
            self._poll_evals()
            for slot in range(cfg.workers):
                self._submit(slot)
            results: dict[int, dict] = {}
            while self.inflight:
                ready, _ = ray.wait(list(self.inflight), num_returns=1, timeout=1.0)
                for ref in ready:
                    slot, res = self._receive(ref)
                    if res is None:
                        self._submit(slot)             # the new worker collects this round's chunk
                    else:
                        results[slot] = res
                del ready
            for slot in sorted(results):
                self._ingest(results[slot])
            end = False
            while self.grad_debt >= 1.0 and not end:
                end = self._learn_one()
            self._publish()
            if end:
                self._end_epoch()

    # ------------------------------------------------------------------ run
    def run(self) -> dict:
        import ray
        cfg = self.cfg
        self._setup()
        self.inflight: dict = {}
        self.parked: list[int] = []
        self.eval_inflight: dict = {}
        self.eval_jobs: dict = {}
        self.eval_queued = None
        self.lags: collections.deque = collections.deque(maxlen=100_000)
        self.win_lags: list[int] = []
        self.win_collect_s, self.win_worker_steps = 0.0, 0
        self.total_collect_s = 0.0
        self.metrics_acc: dict[str, list[float]] = {}
        self.grad_debt = 0.0
        self.publishes = 0
        self.restarts_this_run = 0
        self.run_env_steps = self.run_grad_steps = 0
        self.first_grad_t = None
        self.weights_ref, self.version = None, self.state["grad_steps"]
        self.budget_s = cfg.hours * 3600.0 if cfg.hours > 0 else None
        self.epoch_grad = self.state["grad_steps"] - self.state["epoch"] * cfg.epoch_steps
        self.bar = None
        self.bar_unit = "step"
        self._last_bar = 0.0
        self.start_wall = time.perf_counter() - self.state["wall_s"]
        interrupted, failed = False, None
        started_ray = False
        self.stop = StopRequest()
        on_main = threading.current_thread() is threading.main_thread()
        old_handler = signal.getsignal(signal.SIGINT)
        t_start = time.perf_counter()
        startup_s = 0.0
        try:
            started_ray = init_ray(cfg)
            self._start_actors()
            self._publish()
            startup_s = time.perf_counter() - t_start
            # the clock (and the --hours budget) starts once the workers are up
            self.start_wall = time.perf_counter() - self.state["wall_s"]
            self.t_window, self.env_window, self.grad_window = (time.perf_counter(), self.state["env_steps"],
                                                                self.state["grad_steps"])
            self.run_t0 = time.perf_counter()
            bar_total, self.bar_unit = progress_budget(cfg)
            self.bar = _progress(bar_total, self.bar_unit,
                                 progress_position(self.bar_unit, self.state["wall_s"], self.state["grad_steps"]), cfg.progress)
            with self.stop:                                 # from here a Ctrl-C or SIGTERM ends the loop
                (self._loop_sync if cfg.sync else self._loop_async)()
                if self.stop.signal is None:
                    self._drain_evals()
            interrupted = self.stop.signal is not None
        except KeyboardInterrupt:                           # before the loop (or from a callback)
            interrupted = True
        except BaseException as exc:
            failed = exc
            raise
        finally:
            # a second Ctrl-C or SIGTERM must not leave Ray behind
            old_term = signal.signal(signal.SIGTERM, signal.SIG_IGN) if on_main else None
            if on_main:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
            t_end = time.perf_counter()
            run_s = t_end - getattr(self, "run_t0", t_end)
            try:
                self.state["wall_s"] = time.perf_counter() - self.start_wall
                self._checkpoint("interrupted" if interrupted else ("error" if failed else "end"))
            finally:
                try:
                    self.inflight.clear()
                    self.eval_inflight.clear()
                    self.eval_jobs.clear()
                    self.weights_ref = None
                    for a in self.rollout_actors + self.eval_actors:
                        self._kill(a)
                    self.rollout_actors, self.eval_actors = [], []
                    if started_ray:
                        ray.shutdown()
                finally:
                    if on_main:
                        signal.signal(signal.SIGINT, old_handler)
                    if old_term is not None:
                        signal.signal(signal.SIGTERM, old_term)
                    self.writer.close()
                    if self.bar is not None:
                        self.bar.close()
        st = self.state
        lags = list(self.lags)
        learn_s = (t_end - self.first_grad_t) if self.first_grad_t else 0.0
        summary = {"interrupted": interrupted, "epochs": st["epoch"], "env_steps": st["env_steps"],
                   "grad_steps": st["grad_steps"], "wall_s": st["wall_s"], "checkpoint": self.last_path,
                   "last_eval": st["history"][-1] if st["history"] else None,
                   "mode": "sync" if cfg.sync else "async", "workers": cfg.workers,
                   "worker_restarts": st["worker_restarts"], "eval_restarts": st["eval_restarts"],
                   "run_env_steps": self.run_env_steps, "run_grad_steps": self.run_grad_steps,
                   "run_seconds": round(run_s, 3), "startup_s": round(startup_s, 3),
                   "env_steps_per_s": round(self.run_env_steps / run_s, 2) if run_s > 0 else None,
                   "grad_steps_per_s": round(self.run_grad_steps / run_s, 2) if run_s > 0 else None,
                   "learning_seconds": round(learn_s, 3),
                   # one worker's own collection speed (steps / seconds inside collect): what a worker adds
                   "worker_env_steps_per_s": (round(self.run_env_steps / self.total_collect_s, 1)
                                              if self.total_collect_s > 0 else None),
                   "median_weight_lag": float(statistics.median(lags)) if lags else None,
                   "mean_weight_lag": round(float(np.mean(lags)), 3) if lags else None,
                   "max_weight_lag": int(max(lags)) if lags else None,
                   "publishes": self.publishes}
        atomic_json(summary, os.path.join(cfg.out, "summary.json"))
        return summary


def train_distributed(cfg: TrainConfig, callback=None) -> dict:
    """Distributed training as configured (cfg.workers >= 1); the summary of `loop.train` plus the
    distributed figures (rates, weight lag, restarts)."""
    return DistributedTrainer(cfg, callback).run()
