"""The single-process training loop (the default; docs/training.md).

    collect a chunk (num_envs x chunk_steps transitions) with the current policy -> replay
    -> utd x chunk gradient steps of the learner -> new weights to the collector -> ...

An epoch is `grad_steps_per_epoch` gradient steps; at its end: flying-lap evaluation of the
deterministic policy, TensorBoard points, and an atomic checkpoint (`last.pt`). Ctrl-C also writes
a checkpoint. `--resume` restores the learner, the counters and the epoch history (and the replay
when it was saved with --save-replay; otherwise the replay refills with the current policy).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sys
import time

import numpy as np
import torch

from ..agent import QRSAC, Policy, SequenceReplay, capacity_for_budget, check_fits, needed_keys
from ..agent.networks import ACTOR_KEYS
from ..agent.replay import AI_ACTION_KEY, AI_ACTION_SPEC, obs_specs_from_space
from .checkpoint import atomic_json, atomic_torch_save, keep_policy, load_checkpoint
from .collector import Collector
from .config import TrainConfig
from .evaluate import flying_laps


def learning_starts(batch_size: int, capacity: int, warmup_steps: int, resumed_without_replay: bool) -> int:
    """Transitions the replay must hold before gradient steps (re)start.

    Normally one batch. A run resumed without its saved replay refills it with the current policy
    first, up to the warm-up size (capped by the capacity): learning on a few hundred fresh on-policy
    transitions would overfit them and can undo what the checkpoint had learned.
    """
    if not resumed_without_replay:
        return batch_size
    return max(batch_size, min(warmup_steps, capacity))


class _Writer:
    """TensorBoard when installed, else nothing."""

    def __init__(self, logdir: str):
        try:
            from torch.utils.tensorboard import SummaryWriter
            self.w = SummaryWriter(logdir)
        except Exception:  # noqa: BLE001 - tensorboard missing: keep training
            self.w = None

    def scalar(self, tag, value, step):
        if self.w is not None and value is not None and math.isfinite(float(value)):
            self.w.add_scalar(tag, float(value), step)

    def flush(self):
        if self.w is not None:
            self.w.flush()

    def close(self):
        if self.w is not None:
            self.w.close()


def progress_budget(cfg: TrainConfig) -> tuple[int | None, str]:
    """What the progress bar counts, as (total, unit): seconds for a wall-clock budget (`--hours`, which
    ends the run first when both are given), else gradient steps, out of `--epochs` x the epoch's steps
    when there is an epoch budget and with no total (no ETA) when neither is set."""
    if cfg.hours > 0:
        return int(cfg.hours * 3600.0), "s"
    if cfg.epochs:
        return cfg.epochs * cfg.epoch_steps, "step"
    return None, "step"


def progress_position(unit: str, elapsed_s: float, grad_steps: int) -> int:
    """The bar's position: whole seconds of training for a `s` bar, gradient steps otherwise."""
    return int(elapsed_s) if unit == "s" else int(grad_steps)


def _progress(total: int | None, unit: str, initial: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    bar_format = ("{l_bar}{bar}| {n_fmt}/{total_fmt} " + unit + " [{elapsed}<{remaining}] {postfix}") if total else None
    return tqdm(total=total, initial=min(initial, total) if total else initial, unit=unit, desc="training",
                dynamic_ncols=True, bar_format=bar_format, file=sys.stderr)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _stop_on_sigterm():
    """Make SIGTERM (a scheduler's or `kill`'s stop; background jobs of a shell ignore SIGINT) end
    training like Ctrl-C, with a checkpoint. Returns the previous handler (None off the main thread)."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


def prepare_run_folder(cfg: TrainConfig) -> str:
    """Check the run folder `cfg.out` (new and empty, or holding last.pt with --resume) and return the
    checkpoint path. It creates nothing: the folder is made only once every option and input has been
    checked (just before config.json is written), so a rejected run leaves nothing behind."""
    out = cfg.out
    last = os.path.join(out, "last.pt")
    if cfg.branch_from:
        check_snapshot(cfg.branch_from)
    if cfg.resume:
        if not os.path.isfile(last):
            raise FileNotFoundError(f"--resume: no checkpoint {last!r} to resume from")
    elif os.path.exists(out) and not os.path.isdir(out):
        raise FileExistsError(f"--out {out!r} is a file, not a run folder; choose another --out")
    elif os.path.exists(out) and os.listdir(out):
        hint = "choose a new --out for the branch" if cfg.branch_from else "pass --resume to continue it or choose another --out"
        raise FileExistsError(f"run folder {out!r} exists; {hint}")
    return last


SNAPSHOT_FILES = ("last.pt", "replay.npz")          # what a snapshot needs; best.pt, demo_replay.npz if the run had them


def check_snapshot(folder: str) -> None:
    """A clear error unless `folder` is a snapshot (OUT/snapshots/step_N of a run with --snapshot-steps)."""
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"--branch-from {folder!r}: no such folder (a snapshot is a run's "
                                "OUT/snapshots/step_N, written with --snapshot-steps)")
    missing = [f for f in SNAPSHOT_FILES if not os.path.isfile(os.path.join(folder, f))]
    if missing:
        raise FileNotFoundError(f"--branch-from {folder!r} is not a snapshot: {', '.join(missing)} missing "
                                "(a snapshot is a run's OUT/snapshots/step_N, written with --snapshot-steps)")


def switch_pedal_noise(cfg: TrainConfig, collector, grad_steps: int, writer, bar) -> None:
    """Apply the pedal-noise schedule (--pedal-noise-until-step, --pedal-noise-late-*) at `grad_steps`."""
    due = cfg.pedal_noise_at(grad_steps)
    if due is None:
        return
    std, share = due
    if collector.pedal_noise == std and (share is None or collector.pedal_noise_share == share):
        return
    collector.set_pedal_noise(std, share)
    writer.scalar("collect/pedal_noise", std, grad_steps)
    writer.scalar("collect/pedal_noise_share", collector.pedal_noise_share if std > 0 else 0.0, grad_steps)
    if bar is not None:
        cars = f" on {collector.pedal_noise_share:g} of the cars" if std > 0 else ""
        bar.write(f"grad step {grad_steps}: pedal noise {std:g}{cars}")


# room a snapshot leaves on the disk for the run's own checkpoints after it (bytes)
SNAPSHOT_HEADROOM = 1 << 30


def snapshot_bytes(out: str, replay) -> int:
    """About what a snapshot of this run takes on disk: the replay (saved uncompressed), and the run's
    checkpoint, best epoch and demonstrations as they are now."""
    files = [os.path.join(out, n) for n in ("last.pt", "best.pt", "demo_replay.npz")]
    return int(replay.nbytes()) + sum(os.path.getsize(f) for f in files if os.path.isfile(f))


def write_snapshot(out: str, grad_steps: int, payload: dict, replay, state: dict, resolved: dict) -> str:
    """OUT/snapshots/step_<grad_steps>/: the checkpoint, the replay, best.pt and the demonstrations if
    there are any, the history and the config; written into a temporary folder, then renamed.

    A snapshot holds the whole replay (about 2 GB for a v2 teacher), so it is skipped, with an OSError that
    says how much it needs, when the disk lacks that and SNAPSHOT_HEADROOM more: a full disk would
    otherwise fail the run's next checkpoint. A write that fails midway leaves no partial folder."""
    final = os.path.join(out, "snapshots", f"step_{grad_steps}")
    need, free = snapshot_bytes(out, replay), shutil.disk_usage(out).free
    if free < need + SNAPSHOT_HEADROOM:
        raise OSError(f"snapshot at step {grad_steps} skipped: it needs about {need / 1e9:.1f} GB and "
                      f"{SNAPSHOT_HEADROOM / 1e9:.1f} GB must stay free for the run's checkpoints, the disk of "
                      f"{out!r} has {free / 1e9:.1f} GB (earlier snapshots' replay.npz files can go once "
                      f"no branch needs them)")
    tmp = final + ".tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    try:
        atomic_torch_save(payload, os.path.join(tmp, "last.pt"))
        replay.save(os.path.join(tmp, "replay.npz"))
        for name in ("best.pt", "demo_replay.npz"):
            if os.path.isfile(os.path.join(out, name)):
                shutil.copyfile(os.path.join(out, name), os.path.join(tmp, name))
        atomic_json(state, os.path.join(tmp, "history.json"))
        atomic_json(resolved, os.path.join(tmp, "config.json"))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return final


def train(cfg: TrainConfig) -> dict:
    """Run training as configured; returns a summary (also in the run folder's summary.json)."""
    if cfg.workers > 0:                  # distributed on Ray (docs/distributed.md)
        from .distributed import train_distributed
        return train_distributed(cfg)
    last_path = prepare_run_folder(cfg)
    torch.set_num_threads(cfg.torch_threads())
    if cfg.device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError("--device cuda: no CUDA device is available to torch (a CPU build, or no GPU)")
    agent_cfg = cfg.agent_config()
    env_cfg = cfg.env_config()
    from ..env import RacingVectorEnv
    from .starts import attach_line_starts
    env = RacingVectorEnv(cfg.num_envs, env_cfg)
    attach_line_starts(env, env_cfg)
    space = env.single_observation_space
    keys = needed_keys(agent_cfg.variant)
    specs = obs_specs_from_space(space, keys)
    if agent_cfg.ai_label_weight > 0:
        specs[AI_ACTION_KEY] = AI_ACTION_SPEC
    capacity = cfg.replay_capacity or capacity_for_budget(cfg.replay_gb, specs)
    check_fits(capacity, specs)                      # before anything big is allocated
    obs_shapes = {k: tuple(space[k].shape) for k in space.spaces}
    proprio_names = list(env.proprio_names)
    learner = QRSAC(agent_cfg, obs_shapes, proprio_names, device=cfg.device, seed=cfg.seed)
    replay = SequenceReplay(cfg.num_envs, specs, capacity, agent_cfg.n_step, agent_cfg.gamma, seed=cfg.seed,
                            check_memory=False)
    policy = Policy(agent_cfg, obs_shapes, proprio_names, "cpu", seed=cfg.seed + 1)
    collector = Collector(env, policy, keys, seed=cfg.seed, labeller=ai_labeller(env) if AI_ACTION_KEY in specs else None)
    state = {"env_steps": 0, "grad_steps": 0, "epoch": 0, "wall_s": 0.0, "history": []}
    continuing = cfg.resume or bool(cfg.branch_from)           # from a checkpoint: this run's or a snapshot's
    source = cfg.branch_from or cfg.out
    teacher = load_teacher(cfg.teacher, env_cfg, obs_shapes) if cfg.teacher else None
    if teacher is not None:
        check_teacher_discount(cfg.teacher, teacher["agent_config"], agent_cfg)
        extra = load_teacher(cfg.extra_teacher, env_cfg, obs_shapes, need_critics=False) if cfg.extra_teacher else None
        learner.set_teacher(teacher["actor"], extra=[extra["actor"]] if extra else [])
        if not continuing:
            learner.init_critics_from(teacher["learner"])
    demo_replay = make_demo_replay(cfg, specs, agent_cfg) if cfg.demo_share > 0 else None
    demo_path = os.path.join(cfg.out, "demo_replay.npz")
    replay_restored = False
    if continuing:
        ck = load_checkpoint(os.path.join(source, "last.pt"), map_location=cfg.device)
        learner.load_state_dict(ck["learner"])
        state.update(ck["train_state"])
        rp = os.path.join(source, "replay.npz")
        if os.path.isfile(rp):
            try:
                replay.load(rp)
            except ValueError as exc:
                raise ValueError(f"{rp}: {exc}; give the same --num-envs and --replay-gb (or --replay-capacity) "
                                 "as the run that saved it") from None
            replay_restored = True
        source_demo = os.path.join(source, "demo_replay.npz")
        if demo_replay is not None and os.path.isfile(source_demo):
            demo_replay.load(source_demo)
    min_replay = learning_starts(agent_cfg.batch_size, replay.capacity, cfg.warmup_steps,
                                 continuing and not replay_restored)
    collector.set_weights(learner.policy_weights())
    demo = None
    if cfg.warmup_driver == "builtin" and state["env_steps"] < cfg.warmup_steps:
        from .demo import DemoDriver
        demo = DemoDriver(env, cfg.warmup_noise, seed=cfg.seed)
    elif cfg.warmup_driver == "teacher" and state["env_steps"] < cfg.warmup_steps:
        from .demo import TeacherDriver
        demo = TeacherDriver(teacher["policy"], cfg.warmup_noise, seed=cfg.seed)
    resolved = cfg.resolved()
    resolved["replay"] = {"capacity": replay.capacity, "gb": replay.nbytes() / 1e9, "streams": replay.S}
    resolved["parameters"] = learner.parameter_counts()
    os.makedirs(cfg.out, exist_ok=True)             # only now: everything above has been checked
    if cfg.branch_from:
        for name in ("best.pt", "demo_replay.npz"):   # the branch keeps the snapshot's best epoch so far
            if os.path.isfile(os.path.join(cfg.branch_from, name)):
                shutil.copyfile(os.path.join(cfg.branch_from, name), os.path.join(cfg.out, name))
        resolved["branched_from"] = {"snapshot": os.path.abspath(cfg.branch_from), "grad_steps": state["grad_steps"]}
    atomic_json(resolved, os.path.join(cfg.out, "config.json"))
    writer = _Writer(os.path.join(cfg.out, "tb"))

    def payload(reason: str) -> dict:
        return {"learner": learner.state_dict(), "train_state": state, "config": resolved,
                "agent_config": agent_cfg.to_dict(), "obs_shapes": obs_shapes, "proprio_names": proprio_names,
                "env_config": env_cfg.to_dict(), "reason": reason}

    def checkpoint(reason: str) -> None:
        data = payload(reason)
        atomic_torch_save(data, last_path)
        if reason == "best":
            atomic_torch_save(data, os.path.join(cfg.out, "best.pt"))
        if cfg.save_replay:
            replay.save(os.path.join(cfg.out, "replay.npz"))
        atomic_json({k: v for k, v in state.items()}, os.path.join(cfg.out, "history.json"))

    budget_s = cfg.hours * 3600.0 if cfg.hours > 0 else None
    snapshot_steps = cfg.snapshot_step_list()
    start_wall = time.perf_counter() - state["wall_s"]
    bar_total, bar_unit = progress_budget(cfg)
    bar = _progress(bar_total, bar_unit, progress_position(bar_unit, state["wall_s"], state["grad_steps"]), cfg.progress)
    chunk_transitions = cfg.num_envs * cfg.chunk_steps
    grad_debt = 0.0
    metrics_acc: dict[str, list[float]] = {}
    t_window, env_window, grad_window = time.perf_counter(), state["env_steps"], state["grad_steps"]
    probe_window = collector.probe_steps_taken
    epoch_grad = state["grad_steps"] - state["epoch"] * cfg.epoch_steps
    interrupted = False
    old_handler = signal.getsignal(signal.SIGINT)
    old_term = _stop_on_sigterm()

    def done() -> bool:
        if cfg.epochs and state["epoch"] >= cfg.epochs:
            return True
        return budget_s is not None and time.perf_counter() - start_wall >= budget_s

    try:
        while not done():
            warm = state["env_steps"] < cfg.warmup_steps
            late_reward = cfg.reward_at((time.perf_counter() - start_wall) / 3600.0, state["grad_steps"])
            if late_reward is not None and env.cfg.reward != late_reward:
                env.set_reward(late_reward)
                writer.scalar("collect/w_off_course", late_reward.w_off_course, state["grad_steps"])
                if bar is not None:
                    when = (f"from grad step {cfg.w_off_course_late_from_step}"
                            if cfg.w_off_course_late_from_step is not None else f"from {cfg.w_off_course_late_from:g} h")
                    bar.write(f"{when} (grad step {state['grad_steps']}): off-course weight "
                              f"{late_reward.w_off_course:g}")
            switch_pedal_noise(cfg, collector, state["grad_steps"], writer, bar)
            chunk = collector.collect(cfg.chunk_steps, random_actions=warm, demo=demo if warm else None)
            replay.add_chunk(chunk)
            if warm and demo_replay is not None:
                demo_replay.add_chunk(chunk)
            state["env_steps"] += chunk.num_steps
            if demo_replay is not None and warm and state["env_steps"] >= cfg.warmup_steps:
                demo_replay.save(demo_path)          # the demonstrations never change after the warm-up
            for ret, ln in zip(chunk.episode_returns, chunk.episode_lengths):
                writer.scalar("collect/episode_return", ret, state["env_steps"])
                writer.scalar("collect/episode_length", ln, state["env_steps"])
            if warm or len(replay) < min_replay:
                continue
            grad_debt += cfg.utd * chunk_transitions
            while grad_debt >= 1.0:
                grad_debt -= 1.0
                learner.set_lr_scale(cfg.lr_scale((time.perf_counter() - start_wall) / 3600.0, state["grad_steps"]))
                m = learner.update(sample_batch(replay, demo_replay, agent_cfg.batch_size, cfg.demo_share))
                state["grad_steps"] += 1
                epoch_grad += 1
                for k, v in m.items():
                    metrics_acc.setdefault(k, []).append(v)
                if state["grad_steps"] % cfg.log_every == 0:
                    now = time.perf_counter()
                    dt = max(now - t_window, 1e-9)
                    for k, v in metrics_acc.items():
                        writer.scalar(f"learner/{k}", float(np.mean(v)), state["grad_steps"])
                    writer.scalar("speed/env_steps_per_s", (state["env_steps"] - env_window) / dt, state["grad_steps"])
                    writer.scalar("speed/grad_steps_per_s", (state["grad_steps"] - grad_window) / dt, state["grad_steps"])
                    writer.scalar("collect/env_steps", state["env_steps"], state["grad_steps"])
                    if collector.probe_rate > 0:         # the window's share of transitions that probes drove
                        writer.scalar("collect/throttle_probe_share", (collector.probe_steps_taken - probe_window)
                                      / max(state["env_steps"] - env_window, 1), state["grad_steps"])
                        probe_window = collector.probe_steps_taken
                    metrics_acc = {}
                    t_window, env_window, grad_window = now, state["env_steps"], state["grad_steps"]
                if epoch_grad >= cfg.epoch_steps:
                    break
            collector.set_weights(learner.policy_weights())
            if bar is not None:
                position = progress_position(bar_unit, time.perf_counter() - start_wall, state["grad_steps"])
                bar.update(position - bar.n)
                bar.set_postfix(epoch=state["epoch"], env=state["env_steps"], grad=state["grad_steps"], refresh=False)
                bar.refresh()
            if epoch_grad >= cfg.epoch_steps:
                epoch_grad = 0
                state["epoch"] += 1
                state["wall_s"] = time.perf_counter() - start_wall
                entry = end_of_epoch(cfg, env_cfg, learner, state, writer)
                state["history"].append(entry)
                checkpoint("best" if is_new_best(state, entry) else "epoch")
                if cfg.keeps_policy_at(state["grad_steps"], cfg.epoch_steps):
                    keep_policy(cfg.out, payload("kept"))
                due = [n for n in snapshot_steps if n <= state["grad_steps"] and n not in state.setdefault("snapshots", [])]
                if due:
                    state["snapshots"].extend(due)
                    try:
                        where = write_snapshot(cfg.out, state["grad_steps"], payload("snapshot"), replay, state,
                                               resolved)
                        note = f"snapshot at grad step {state['grad_steps']}: {where} (--branch-from it)"
                    except OSError as exc:      # a snapshot is a convenience: the run goes on without it
                        note = f"warning: {exc}"
                    if bar is not None:
                        bar.write(note)
                    elif note.startswith("warning"):
                        print(note, file=sys.stderr)
                if bar is not None:
                    bar.write(_epoch_line(entry))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        signal.signal(signal.SIGINT, old_handler)
        state["wall_s"] = time.perf_counter() - start_wall
        # on Ctrl-C (or SIGTERM), ignore a second one until the checkpoint is written
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if old_term is not None:
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        try:
            checkpoint("interrupted" if interrupted else "end")
        finally:
            signal.signal(signal.SIGINT, old_handler)
            if old_term is not None:
                signal.signal(signal.SIGTERM, old_term)
            writer.close()
            if bar is not None:
                bar.close()
    summary = {"interrupted": interrupted, "epochs": state["epoch"], "env_steps": state["env_steps"],
               "grad_steps": state["grad_steps"], "wall_s": state["wall_s"], "checkpoint": last_path,
               "last_eval": state["history"][-1] if state["history"] else None}
    atomic_json(summary, os.path.join(cfg.out, "summary.json"))
    return summary


def ai_labeller(env):
    """The built-in AI without noise, one per car of `env`: the labels of DAgger through the replay."""
    from .demo import DemoDriver
    return DemoDriver(env, noise=0.0)


def make_demo_replay(cfg: TrainConfig, specs, agent_cfg) -> SequenceReplay:
    """The demonstration replay: holds the whole warm-up (and the episode-end slots) for good."""
    slack = cfg.num_envs * (agent_cfg.n_step + 3)
    capacity = int(cfg.warmup_steps * 1.1) + slack
    check_fits(capacity, specs)
    return SequenceReplay(cfg.num_envs, specs, capacity, agent_cfg.n_step, agent_cfg.gamma, seed=cfg.seed + 7,
                          check_memory=False)


def merge_batches(a: dict, b: dict) -> dict:
    """Two replay batches as one (rows of `a`, then of `b`)."""
    out = {}
    for k, v in a.items():
        out[k] = merge_batches(v, b[k]) if isinstance(v, dict) else np.concatenate([v, b[k]])
    return out


def sample_batch(replay: SequenceReplay, demo_replay: SequenceReplay | None, batch_size: int,
                 demo_share: float) -> dict:
    """A batch of `batch_size`: round(demo_share * batch_size) rows from the demonstrations (RLPD's
    symmetric sampling, at a fixed share), the rest from the replay."""
    n_demo = int(round(demo_share * batch_size)) if demo_replay is not None and len(demo_replay) > 0 else 0
    if n_demo == 0:
        return replay.sample(batch_size)
    batch = merge_batches(replay.sample(batch_size - n_demo), demo_replay.sample(n_demo))
    batch["demo"] = np.arange(batch_size) >= batch_size - n_demo        # rows from the demonstrations
    return batch


# agents that can teach: their critics read the course points, as every student's do
TEACHER_VARIANTS = ("privileged", "vision")


def load_teacher(path: str, env_cfg, obs_shapes: dict, need_critics: bool = True) -> dict:
    """A checkpoint as a teacher: its actor (frozen, on the learner's side), a `Policy` of it for the
    warm-up, and its learner state (for the critics). A teacher is privileged (its actor reads the course
    points) or vision (its actor reads the camera image, so it labels only a replay that stores images:
    another generation of a vision agent); either way its critics read the course points. It must have
    been trained on the same track, car and tyre, with the same view of the course (and, for a vision
    teacher, the same camera image), and see observations of the same shapes. need_critics=False (an
    --extra-teacher, which only labels states) also takes a policy-only export."""
    from ..agent import AgentConfig
    from ..agent.qrsac import build_actor
    from .checkpoint import CRITIC_STATE_KEYS, env_config_from_checkpoint, policy_from_checkpoint
    policy, ck = policy_from_checkpoint(path)
    if need_critics and not all(k in ck["learner"] for k in CRITIC_STATE_KEYS):
        raise ValueError(f"--teacher {path!r} holds no critics (a policy-only export), and a teacher's critics start "
                         f"the student's: pass its training checkpoint, or a file of `pixelracer export --with-critics`")
    tcfg = AgentConfig(**{k: v for k, v in ck["agent_config"].items() if k in AgentConfig.__dataclass_fields__})
    if tcfg.variant not in TEACHER_VARIANTS:
        raise ValueError(f"--teacher {path!r} is a {tcfg.variant!r} agent, whose critics read the image; a teacher "
                         f"must be one of {', '.join(TEACHER_VARIANTS)} (critics on the course points)")
    mine, theirs = env_cfg.resolved(), env_config_from_checkpoint(ck).resolved()
    differ = [k for k in ("track", "car", "tyre") if mine[k] != theirs[k]]
    if differ:
        raise ValueError(f"--teacher {path!r} was trained on another task ({', '.join(f'{k} {theirs[k]!r}' for k in differ)}; "
                         f"this run: {', '.join(f'{k} {mine[k]!r}' for k in differ)})")
    # the critics start from the teacher's: the course points must mean the same, not only have its shape
    theirs_env = env_config_from_checkpoint(ck)
    view = [k for k in ("course_horizon_s", "course_min_speed")
            if float(getattr(env_cfg, k)) != float(getattr(theirs_env, k))]
    if view:
        hint = json.dumps({k: getattr(theirs_env, k) for k in view})
        raise ValueError(f"--teacher {path!r} was trained with another view of the course "
                         f"({', '.join(f'{k} {getattr(theirs_env, k)}' for k in view)}; this run: "
                         f"{', '.join(f'{k} {getattr(env_cfg, k)}' for k in view)}): its critics would read these "
                         f"course points wrongly; pass the teacher's values: --env-options '{hint}'")
    for field, option in (("w_tyres_off", "--w-tyres-off"), ("edge_margin_m", "--edge-margin"),
                          ("edge_price", "--edge-price")):
        mine_w, theirs_w = getattr(env_cfg.reward, field), getattr(theirs_env.reward, field)
        if need_critics and mine_w != theirs_w:
            raise ValueError(f"--teacher {path!r} was trained with {option} {theirs_w}, this run has {mine_w}: the "
                             f"student's critics start from the teacher's, which value that reward; pass "
                             f"{option} {theirs_w}")
    reads_image = "image" in ACTOR_KEYS[tcfg.variant]
    if reads_image and "image" not in obs_shapes:
        raise ValueError(f"--teacher {path!r} is a vision agent: it labels the replay's camera images, and this run "
                         f"stores none (its agent does not see the image); use a privileged teacher")
    camera = [k for k in ("image_size", "grayscale", "mirror") if getattr(env_cfg, k) != getattr(theirs_env, k)]
    if reads_image and camera:
        raise ValueError(f"--teacher {path!r} is a vision agent trained on another camera image "
                         f"({', '.join(f'{k} {getattr(theirs_env, k)!r}' for k in camera)}; this run: "
                         f"{', '.join(f'{k} {getattr(env_cfg, k)!r}' for k in camera)}): it would label images "
                         f"it has never seen; pass the teacher's values with --env-options")
    for k in ("course", "proprio") + (("image",) if reads_image else ()):
        if tuple(ck["obs_shapes"][k]) != tuple(obs_shapes[k]):
            raise ValueError(f"--teacher {path!r} sees {k} of shape {tuple(ck['obs_shapes'][k])}, this env "
                             f"{tuple(obs_shapes[k])}")
    actor = build_actor(tcfg, {k: tuple(v) for k, v in ck["obs_shapes"].items()}, ck.get("proprio_names"))
    actor.load_state_dict(ck["learner"]["avg_actor" if policy.weights == "average" else "actor"])
    return {"actor": actor, "policy": policy, "learner": ck["learner"], "path": path, "agent_config": tcfg}


def check_teacher_discount(path: str, teacher_cfg, agent_cfg) -> None:
    """The student's critics start from the teacher's, which value the teacher's discounted return:
    a student with another discount would start from critics of another quantity."""
    if float(teacher_cfg.gamma) != float(agent_cfg.gamma):
        raise ValueError(f"--teacher {path!r} was trained with gamma {teacher_cfg.gamma}, this run has "
                         f"{agent_cfg.gamma}: the student's critics start from the teacher's, which value that "
                         f"discount; pass --gamma {teacher_cfg.gamma}")


def is_new_best(state: dict, entry: dict) -> bool:
    """Whether the epoch's evaluation set a new best valid lap (then recorded in state)."""
    lap = entry.get("eval_best_valid_lap_s")
    best = state.get("best_valid_lap_s")
    if best is None:   # a run started before best.pt existed: its best so far is in the history
        earlier = [e.get("eval_best_valid_lap_s") for e in state.get("history", []) if e is not entry]
        earlier = [t for t in earlier if t is not None]
        best = min(earlier) if earlier else None
    if lap is None or (best is not None and lap >= best):
        return False
    state["best_valid_lap_s"] = lap
    state["best_epoch"] = entry["epoch"]
    return True


def end_of_epoch(cfg: TrainConfig, env_cfg, learner: QRSAC, state: dict, writer: _Writer) -> dict:
    entry = {"epoch": state["epoch"], "env_steps": state["env_steps"], "grad_steps": state["grad_steps"],
             "wall_s": round(state["wall_s"], 1)}
    if cfg.eval_laps > 0:
        t0 = time.perf_counter()
        pol = learner.make_policy("cpu", average=True)     # the averaged actor when the agent keeps one
        res = flying_laps(env_cfg, pol.driver(deterministic=True), cfg.eval_laps, cfg.eval_max_lap_s)
        res["eval_seconds"] = time.perf_counter() - t0
        record_eval(entry, res, writer, state["env_steps"], int(state["wall_s"]))
    writer.flush()
    return entry


def record_eval(entry: dict, res: dict, writer: _Writer, step: int, wall_s: int) -> None:
    """Merge a flying-lap evaluation result into an epoch's history entry and log it to TensorBoard
    (against env steps, and the lap time and progress also against wall-clock seconds)."""
    entry.update({"eval_return": res.get("return"), "eval_progress_m": res.get("progress_m"),
                  "eval_laps_completed": res["laps_completed"], "eval_valid_laps": res["valid_laps"],
                  "eval_lap_times": res["lap_times"], "eval_valid": res["valid"],
                  "eval_best_valid_lap_s": res["best_valid_lap_s"], "eval_stop": res.get("stop_reason"),
                  "eval_seconds": round(res.get("eval_seconds", 0.0), 1)})
    if "policy_version" in res:
        entry["eval_policy_version"] = res["policy_version"]
    writer.scalar("eval/return", res.get("return"), step)
    writer.scalar("eval/progress_m", res.get("progress_m"), step)
    writer.scalar("eval/laps_completed", res["laps_completed"], step)
    writer.scalar("eval/valid_laps", res["valid_laps"], step)
    if res["lap_times"]:
        writer.scalar("eval/lap_time_s", min(res["lap_times"]), step)
    if res["best_valid_lap_s"] is not None:
        writer.scalar("eval/best_valid_lap_s", res["best_valid_lap_s"], step)
        writer.scalar("eval/best_valid_lap_s_vs_wall", res["best_valid_lap_s"], wall_s)
    writer.scalar("eval/progress_m_vs_wall", res.get("progress_m"), wall_s)


def _epoch_line(e: dict) -> str:
    s = f"epoch {e['epoch']}: env {e['env_steps']:,} grad {e['grad_steps']:,} wall {e['wall_s']:.0f}s"
    if e.get("eval_return") is not None and e.get("eval_progress_m") is not None:
        best = e["eval_best_valid_lap_s"]
        s += (f" | eval return {e['eval_return']:.1f} progress {e['eval_progress_m']:.0f} m laps "
              f"{e['eval_laps_completed']} valid {e['eval_valid_laps']}"
              + (f" best {best:.3f}s" if best is not None else ""))
    return s
