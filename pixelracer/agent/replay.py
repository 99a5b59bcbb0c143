"""Multi-step replay: a ring of per-stream sequences, each observation stored once.

Layout. The buffer holds `num_streams` sequences (one per car of every collector; a stream id is
global, so Ray workers can share one buffer), each a ring of `L = capacity // num_streams` slots.
Slot t of a stream holds the observation o_t and, when it starts a transition, the action a_t, the
reward r_t and whether that step terminated or was truncated. The next observation of slot t is
always slot t + 1, so nothing is stored twice: when an episode ends at step t, the episode's last
observation (the vector env's `final_obs`) goes into one extra slot t + 1 that starts no transition,
and the next episode's first observation follows in t + 2. Images stay uint8.

Sampling (`sample`) draws a start slot uniformly among those whose n following slots are written,
gathers the n rewards and end flags of the window and computes the n-step return with
`losses.n_step_returns`: the window stops at the first step that ends the episode; a termination
gives a zero bootstrap discount, a time-limit truncation bootstraps from the final observation.

Capacity comes from a memory budget (`capacity_for_budget`) and is checked against the RAM that is
available before anything is allocated (`check_fits`): the paper's 2.5M transitions of 64x64x3 images
are about 31 GB of images alone.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .losses import n_step_returns

# per slot besides the observation: action (2 float32), reward (float32), 3 flags
_SLOT_EXTRA_BYTES = 2 * 4 + 4 + 3

# An observation key that is not the env's: the built-in AI's action in that state, written by a collector
# with a labeller (`train.demo.DemoDriver` without noise) for DAgger through the replay (docs/training.md)
AI_ACTION_KEY = "ai_action"
AI_ACTION_SPEC = ((2,), np.dtype(np.float32))


@dataclass
class TransitionChunk:
    """T consecutive steps of E cars: what a collector hands to the learner (plain numpy, picklable).

    obs[k]: (T, E, ...) the observation each action was taken in; action (T, E, 2); reward,
    terminated, truncated (T, E). final_obs[k]: (K, ...) the last observations of the K episodes that
    ended in this chunk, in the order of `final_index` (K, 2) = (t, e) pairs. stream_ids (E,): global
    stream of each car. fresh: obs[0] comes from a fresh reset rather than continuing the stream's
    previous chunk (a collector that (re)started). episode_returns / episode_lengths: of the
    episodes that ended in the chunk (for logging). off_policy (T, E) bool or None: the action was
    not the policy's (a throttle probe's); the n-step returns of earlier transitions stop before it,
    so that they follow the policy only (None: every action is the policy's).
    """

    obs: dict[str, np.ndarray]
    action: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: dict[str, np.ndarray]
    final_index: np.ndarray
    stream_ids: np.ndarray
    fresh: bool = False
    episode_returns: list[float] = field(default_factory=list)
    episode_lengths: list[int] = field(default_factory=list)
    off_policy: np.ndarray | None = None

    @property
    def num_steps(self) -> int:
        return int(self.action.shape[0] * self.action.shape[1])


def obs_specs_from_space(space, keys) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """{key: (shape, dtype)} for the given keys of a gymnasium Dict space."""
    out = {}
    for k in keys:
        if k not in space.spaces:
            raise ValueError(f"observation key {k!r} not in the env's observation ({list(space.spaces)})")
        out[k] = (tuple(space[k].shape), np.dtype(space[k].dtype))
    return out


def slot_bytes(obs_specs) -> int:
    """Bytes of one slot (one transition) in the buffer."""
    return sum(int(np.prod(shape)) * np.dtype(dt).itemsize for shape, dt in obs_specs.values()) + _SLOT_EXTRA_BYTES


def capacity_for_budget(budget_gb: float, obs_specs) -> int:
    """Transitions that fit in `budget_gb` (1 GB = 1e9 bytes)."""
    if budget_gb <= 0:
        raise ValueError(f"replay memory budget must be > 0 GB, got {budget_gb}")
    return int(budget_gb * 1e9 // slot_bytes(obs_specs))


def available_ram_bytes() -> int | None:
    """MemAvailable (Linux), else physical memory, else None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def check_fits(capacity: int, obs_specs, available: int | None = None, headroom: float = 0.9) -> int:
    """Raise MemoryError (before allocating) if `capacity` slots exceed `headroom` of available RAM."""
    need = capacity * slot_bytes(obs_specs)
    available = available_ram_bytes() if available is None else available
    if available is not None and need > headroom * available:
        img = ""
        if "image" in obs_specs:
            shape, dt = obs_specs["image"]
            img = f" ({capacity * int(np.prod(shape)) * np.dtype(dt).itemsize / 1e9:.1f} GB of it images)"
        raise MemoryError(
            f"a replay buffer of {capacity:,} transitions needs {need / 1e9:.1f} GB{img}, but only "
            f"{available / 1e9:.1f} GB of RAM is available ({headroom:.0%} usable); lower the replay budget "
            f"(--replay-gb) or the capacity (--replay-capacity)")
    return need


class SequenceReplay:
    """The ring of per-stream sequences (see the module docstring)."""

    def __init__(self, num_streams: int, obs_specs, capacity: int, n_step: int = 7, gamma: float = 0.9896,
                 seed: int | None = None, check_memory: bool = True):
        if num_streams < 1:
            raise ValueError("num_streams must be >= 1")
        self.S = int(num_streams)
        self.L = int(capacity) // self.S
        if self.L < n_step + 3:
            raise ValueError(f"replay capacity {capacity} is too small for {num_streams} streams and "
                             f"n_step {n_step} (need at least {(n_step + 3) * num_streams})")
        self.obs_specs = {k: (tuple(s), np.dtype(d)) for k, (s, d) in obs_specs.items()}
        self.n_step, self.gamma = int(n_step), float(gamma)
        self.capacity = self.S * self.L
        if check_memory:
            check_fits(self.capacity, self.obs_specs)
        S, L = self.S, self.L
        self.obs = {k: np.zeros((S, L, *shape), dtype=dt) for k, (shape, dt) in self.obs_specs.items()}
        self.action = np.zeros((S, L, 2), dtype=np.float32)
        self.reward = np.zeros((S, L), dtype=np.float32)
        self.term = np.zeros((S, L), dtype=bool)
        self.trunc = np.zeros((S, L), dtype=bool)
        self.valid = np.zeros((S, L), dtype=bool)     # slot starts a transition
        # the slot's action was not the policy's (TransitionChunk.off_policy); not in _SLOT_EXTRA_BYTES, so
        # that --replay-gb gives the capacities (and the runs) it gave before
        self.off_policy = np.zeros((S, L), dtype=bool)
        self.count = np.zeros(S, dtype=np.int64)      # slots written per stream (logical length)
        self.rng = np.random.default_rng(seed)
        self.transitions_added = 0

    # ---- writing ----
    def _write(self, streams: np.ndarray, obs: dict, action, reward, term, trunc, valid: bool,
               off_policy=False) -> None:
        pos = self.count[streams] % self.L
        self.off_policy[streams, pos] = off_policy
        for k in self.obs:
            self.obs[k][streams, pos] = obs[k]
        self.action[streams, pos] = action
        self.reward[streams, pos] = reward
        self.term[streams, pos] = term
        self.trunc[streams, pos] = trunc
        self.valid[streams, pos] = valid
        self.count[streams] += 1

    def _break(self, streams: np.ndarray) -> None:
        """The streams' next observation does not follow their last slot: turn that slot into a
        final-observation slot (it is the true next observation of the slot before, which now ends
        by truncation and bootstraps from it)."""
        for s in streams:
            c = self.count[s]
            if c == 0:
                continue
            last = (c - 1) % self.L
            if self.valid[s, last]:
                self.valid[s, last] = False
                self.term[s, last] = self.trunc[s, last] = False
                self.reward[s, last] = 0.0
                if c >= 2:
                    prev = (c - 2) % self.L
                    if self.valid[s, prev] and not (self.term[s, prev] or self.trunc[s, prev]):
                        self.trunc[s, prev] = True

    def add_chunk(self, chunk: TransitionChunk) -> None:
        streams = np.asarray(chunk.stream_ids, dtype=np.int64)
        if streams.min() < 0 or streams.max() >= self.S:
            raise ValueError(f"stream ids must lie in [0, {self.S})")
        if chunk.fresh:
            self._break(streams)
        T = chunk.action.shape[0]
        finals: dict[tuple[int, int], int] = {(int(t), int(e)): j for j, (t, e) in enumerate(chunk.final_index)}
        for t in range(T):
            self._write(streams, {k: chunk.obs[k][t] for k in self.obs}, chunk.action[t], chunk.reward[t],
                        chunk.terminated[t], chunk.truncated[t], True,
                        False if chunk.off_policy is None else chunk.off_policy[t])
            done = np.nonzero(np.asarray(chunk.terminated[t]) | np.asarray(chunk.truncated[t]))[0]
            if done.size:
                js = [finals[(t, int(e))] for e in done]
                fo = {k: chunk.final_obs[k][js] for k in self.obs}
                z = np.zeros(done.size)
                self._write(streams[done], fo, np.zeros((done.size, 2)), z, False, False, False)
        self.transitions_added += chunk.num_steps

    # ---- reading ----
    def __len__(self) -> int:
        """Transitions currently sampleable."""
        return int(self._available().sum())

    def _available(self) -> np.ndarray:
        """Per stream, the number of candidate start slots (written, with n slots after them)."""
        lo = np.maximum(0, self.count - self.L)
        hi = self.count - 1 - self.n_step          # inclusive last candidate
        return np.maximum(0, hi - lo + 1)

    def sample(self, batch_size: int) -> dict:
        """A batch: obs, action, returns, discount, next_obs, steps (m) as numpy arrays."""
        avail = self._available()
        total = avail.sum()
        if total <= 0:
            raise ValueError("the replay holds no complete n-step window yet")
        starts_s, starts_i = [], []
        need = batch_size
        while need > 0:
            k = int(need * 1.1) + 8
            s = self.rng.choice(self.S, size=k, p=avail / total)
            lo = np.maximum(0, self.count[s] - self.L)
            i = lo + (self.rng.random(k) * avail[s]).astype(np.int64)
            ok = self.valid[s, i % self.L]
            s, i = s[ok][:need], i[ok][:need]
            starts_s.append(s)
            starts_i.append(i)
            need -= len(s)
        s = np.concatenate(starts_s)
        i = np.concatenate(starts_i)
        win = (i[:, None] + np.arange(self.n_step)[None, :]) % self.L
        trunc = self.trunc[s[:, None], win]
        later_off = self.off_policy[s[:, None], win[:, 1:]]
        if later_off.any():                 # stop before a later action that was not the policy's
            trunc = trunc.copy()
            trunc[:, :-1] |= later_off
        R, disc, m = n_step_returns(self.reward[s[:, None], win], self.term[s[:, None], win], trunc, self.gamma)
        pos, nxt = i % self.L, (i + m) % self.L
        return {
            "obs": {k: v[s, pos] for k, v in self.obs.items()},
            "action": self.action[s, pos],
            "returns": R, "discount": disc, "steps": m,
            "next_obs": {k: v[s, nxt] for k, v in self.obs.items()},
        }

    # ---- persistence ----
    def save(self, path: str) -> None:
        """Write the buffer to `path` (.npz, uncompressed) atomically."""
        tmp = f"{path}.tmp"
        arrays = {f"obs_{k}": v for k, v in self.obs.items()}
        arrays.update(action=self.action, reward=self.reward, term=self.term, trunc=self.trunc, valid=self.valid,
                      off_policy=self.off_policy, count=self.count, meta=np.array([self.S, self.L, self.n_step, self.transitions_added]))
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)

    def load(self, path: str) -> None:
        with np.load(path) as z:
            S, L, n, added = (int(x) for x in z["meta"])
            if (S, L) != (self.S, self.L):
                raise ValueError(f"saved replay has {S} streams x {L} slots, this one {self.S} x {self.L}")
            for k in self.obs:
                self.obs[k][...] = z[f"obs_{k}"]
            for name in ("action", "reward", "term", "trunc", "valid", "count"):
                getattr(self, name)[...] = z[name]
            self.off_policy[...] = z["off_policy"] if "off_policy" in z.files else False   # older files: none
            self.transitions_added = added
        # the collector restarts from fresh resets: cut every stream
        self._break(np.arange(self.S))

    def nbytes(self) -> int:
        return self.capacity * slot_bytes(self.obs_specs)


def paper_replay_gb(capacity: int = 2_500_000, image_shape=(64, 64, 3)) -> float:
    """GB of images alone for the paper's buffer (about 31 GB)."""
    return capacity * math.prod(image_shape) / 1e9
