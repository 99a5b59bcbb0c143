"""Collection: a vector env and a policy copy that turn weights into chunks of transitions.

This is the collection side of the narrow interface between collection and learning:

    collector = Collector(env, policy, stream_offset=0)
    collector.set_weights(learner.policy_weights())      # weights in (CPU tensors)
    chunk = collector.collect(steps)                       # a TransitionChunk out (plain numpy)
    learner_replay.add_chunk(chunk)

Nothing else passes between them, so a Ray rollout worker can hold a `Collector` and ship its chunks
(picklable numpy) to the learner process; `stream_offset` gives each worker's cars their own replay
streams.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtr

from ..agent.replay import AI_ACTION_KEY, TransitionChunk


class Collector:
    """Steps `env` (a RacingVectorEnv) with `policy` (pixelracer.agent.Policy) or random actions."""

    def __init__(self, env, policy, keys: tuple[str, ...], stream_offset: int = 0, seed: int | None = None,
                 noise_rho: float | None = None, labeller=None):
        self.env, self.policy, self.keys = env, policy, tuple(keys)
        # labeller(obs, infos) -> (E, 2): the built-in AI's action in every state the collection visits, stored
        # as the observation key `ai_action` (DAgger through the replay); told `episodes_ended` like a demo
        self.labeller = labeller
        # exploration noise: per car and action dimension an AR(1) Gaussian z (stationary N(0, 1)), fed
        # through the normal CDF as the policy's uniform sampling noise (and 2u - 1 as the warm-up's
        # random action): marginals unchanged, consecutive draws correlated (default: the agent's noise_rho)
        if noise_rho is None:
            noise_rho = float(getattr(getattr(policy, "cfg", None), "noise_rho", 0.0))
        self.noise_rho = float(noise_rho)
        self._z = None
        # extra pedal noise on the policy's actions (the agent's pedal_noise, pedal_noise_rho): its own
        # random stream, so the other draws are the same with and without it
        agent_cfg = getattr(policy, "cfg", None)
        self.pedal_noise = float(getattr(agent_cfg, "pedal_noise", 0.0))
        self.pedal_noise_rho = float(getattr(agent_cfg, "pedal_noise_rho", 0.0))
        self.pedal_noise_share = float(getattr(agent_cfg, "pedal_noise_share", 1.0))
        self._pedal_cars = self._first_cars(self.pedal_noise_share, env.num_envs)
        self._pedal_rng = np.random.default_rng(None if seed is None else [int(seed), 7919])
        self._zp = None
        # extra steering noise (the agent's steer_noise, steer_noise_rho): the last cars, its own random stream
        self.steer_noise = float(getattr(agent_cfg, "steer_noise", 0.0))
        self.steer_noise_rho = float(getattr(agent_cfg, "steer_noise_rho", 0.0))
        self._steer_cars = self._first_cars(float(getattr(agent_cfg, "steer_noise_share", 1.0)), env.num_envs)[::-1].copy()
        self._steer_rng = np.random.default_rng(None if seed is None else [int(seed), 15485863])
        self._zs = None
        # throttle probes (the agent's throttle_probe_*): the last cars, their own random stream
        self.probe_rate = float(getattr(agent_cfg, "throttle_probe_rate", 0.0))
        self.probe_steps = int(getattr(agent_cfg, "throttle_probe_steps", 30))
        n_probe = round(float(getattr(agent_cfg, "throttle_probe_share", 1.0)) * env.num_envs)
        self._probe_cars = np.arange(env.num_envs) >= env.num_envs - n_probe
        self._probe_rng = np.random.default_rng(None if seed is None else [int(seed), 104729])
        self._probe_left = np.zeros(env.num_envs, dtype=np.int64)
        self.probe_steps_taken = 0                 # collected transitions driven by a probe (for the logs)
        self.n = env.num_envs
        self.stream_ids = np.arange(stream_offset, stream_offset + self.n)
        self.rng = np.random.default_rng(seed)
        self._seed = seed
        self.obs = None
        self.infos = None
        self.fresh = True
        self.ep_return = np.zeros(self.n)
        self.ep_len = np.zeros(self.n, dtype=np.int64)
        self.env_steps = 0

    def set_weights(self, weights) -> None:
        self.policy.load_weights(weights)

    @staticmethod
    def _first_cars(share: float, n: int) -> np.ndarray:
        """(n,) 1.0 for the first round(share * n) cars (those whose pedal gets the extra noise), else 0.0."""
        return (np.arange(n) < round(share * n)).astype(np.float32)

    def set_pedal_noise(self, std: float, share: float | None = None) -> None:
        """From the next step on, the extra pedal noise has std `std` (0: none), on the first `share` of the
        cars if given (else on the same cars as before); its AR(1) state and random stream carry on, so
        the other draws stay the same."""
        if not (math.isfinite(std) and std >= 0.0):
            raise ValueError(f"pedal noise std must be finite and >= 0, got {std}")
        if share is not None:
            if not 0.0 < share <= 1.0:
                raise ValueError(f"pedal noise share must lie in (0, 1], got {share}")
            self.pedal_noise_share = float(share)
            self._pedal_cars = self._first_cars(self.pedal_noise_share, self.n)
        if std > 0 and self._zp is None and self.obs is not None:
            self._zp = self._pedal_rng.standard_normal(self.n)
        self.pedal_noise = float(std)

    def _reset(self) -> None:
        obs, self.infos = self.env.reset(seed=self._seed)
        self.obs = {k: obs[k] for k in self.keys}
        self.fresh = True
        if self.labeller is not None:
            self.labeller.episodes_ended(np.arange(self.n))
        self.ep_return[:] = 0.0
        self.ep_len[:] = 0
        if self.noise_rho > 0:
            self._z = self.rng.standard_normal((self.n, 2))
        if self.pedal_noise > 0:
            self._zp = self._pedal_rng.standard_normal(self.n)
        if self.steer_noise > 0:
            self._zs = self._steer_rng.standard_normal(self.n)

    def _noise(self) -> np.ndarray:
        """(E, 2) uniform(0, 1) noise for this step (a car whose episode ended restarts its z)."""
        rho = self.noise_rho
        eps = self.rng.standard_normal((self.n, 2))
        self._z = rho * self._z + math.sqrt(1.0 - rho * rho) * eps
        return ndtr(self._z)

    @staticmethod
    def _ar1_step(z: np.ndarray, rho: float, rng: np.random.Generator) -> np.ndarray:
        """The next state of a stationary N(0, 1) AR(1) process with correlation `rho`."""
        return rho * z + math.sqrt(1.0 - rho * rho) * rng.standard_normal(z.shape[0])

    @staticmethod
    def _noised(a: np.ndarray, col: int, std: float, z: np.ndarray, cars: np.ndarray) -> np.ndarray:
        """A copy of the actions with std x z added to column `col` of the chosen cars, clipped to [-1, 1]."""
        a = np.array(a, dtype=np.float32, copy=True)
        a[:, col] = np.clip(a[:, col] + std * z * cars, -1.0, 1.0)
        return a

    def _add_pedal_noise(self, a: np.ndarray) -> np.ndarray:
        """The policy's actions with this step's AR(1) pedal noise added (stationary std `pedal_noise`)."""
        self._zp = self._ar1_step(self._zp, self.pedal_noise_rho, self._pedal_rng)
        return self._noised(a, 1, self.pedal_noise, self._zp, self._pedal_cars)

    def _add_steer_noise(self, a: np.ndarray) -> np.ndarray:
        """The actions with this step's AR(1) steering noise added (stationary std `steer_noise`)."""
        self._zs = self._ar1_step(self._zs, self.steer_noise_rho, self._steer_rng)
        return self._noised(a, 0, self.steer_noise, self._zs, self._steer_cars)

    def _apply_throttle_probes(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(actions with full throttle on the cars in a probe, (E,) mask of those cars); each probe car not
        in one starts one with chance `probe_rate`, lasting U{1..probe_steps} steps (this step included).
        The draws are made for every car every step, so the stream does not depend on who probes."""
        start_draw = self._probe_rng.random(self.n)
        length_draw = self._probe_rng.integers(1, self.probe_steps + 1, self.n)
        start = self._probe_cars & (self._probe_left == 0) & (start_draw < self.probe_rate)
        self._probe_left[start] = length_draw[start]
        active = self._probe_left > 0
        if active.any():
            a = np.array(a, dtype=np.float32, copy=True)
            a[active, 1] = 1.0
            self._probe_left[active] -= 1
            self.probe_steps_taken += int(active.sum())
        return a, active

    def collect(self, steps: int, random_actions: bool = False, demo=None) -> TransitionChunk:
        """`steps` steps of every car (steps * num_envs transitions).

        demo: a batch driver `demo(obs, infos) -> (E, 2) actions` (e.g. `train.demo.DemoDriver`) to act
        instead of the policy; it is told `episodes_ended(cars)` after autoresets.
        """
        if self.obs is None:
            self._reset()
        T, E = int(steps), self.n
        obs_buf = {k: np.empty((T, E, *self.obs[k].shape[1:]), dtype=self.obs[k].dtype) for k in self.keys}
        if self.labeller is not None:
            obs_buf[AI_ACTION_KEY] = np.empty((T, E, 2), dtype=np.float32)
        act = np.empty((T, E, 2), dtype=np.float32)
        off = np.zeros((T, E), dtype=bool) if self.probe_rate > 0 else None   # probe actions (not the policy's)
        rew = np.empty((T, E), dtype=np.float32)
        term = np.empty((T, E), dtype=bool)
        trunc = np.empty((T, E), dtype=bool)
        finals: dict[str, list] = {k: [] for k in self.keys}
        final_index: list[tuple[int, int]] = []
        ep_returns, ep_lengths = [], []
        for t in range(T):
            for k in self.keys:
                obs_buf[k][t] = self.obs[k]
            if self.labeller is not None:
                obs_buf[AI_ACTION_KEY][t] = self.labeller(self.obs, self.infos)
            u = self._noise() if self.noise_rho > 0 else None     # None: independent draws (the default)
            if demo is not None:
                a = demo(self.obs, self.infos)
            elif random_actions:
                a = (self.rng.uniform(-1.0, 1.0, (E, 2)) if u is None else 2.0 * u - 1.0).astype(np.float32)
            else:
                a = self.policy.act(self.obs, deterministic=False, noise=u)
                if self.pedal_noise > 0:
                    a = self._add_pedal_noise(a)
                if self.steer_noise > 0:
                    a = self._add_steer_noise(a)
                if self.probe_rate > 0:
                    a, off[t] = self._apply_throttle_probes(a)
            nobs, r, te, tr, info = self.env.step(a)
            self.infos = info
            act[t], rew[t], term[t], trunc[t] = a, r, te, tr
            self.ep_return += r
            self.ep_len += 1
            done = np.nonzero(te | tr)[0]
            if done.size and demo is not None:
                demo.episodes_ended(done)
            if done.size and self.labeller is not None:
                self.labeller.episodes_ended(done)
            if done.size and u is not None:
                self._z[done] = self.rng.standard_normal((done.size, 2))
            if done.size and self._zp is not None:
                self._zp[done] = self._pedal_rng.standard_normal(done.size)
            if done.size and self._zs is not None:
                self._zs[done] = self._steer_rng.standard_normal(done.size)
            if done.size:
                self._probe_left[done] = 0                # a probe does not carry into the next episode
            for e in done:
                fo = info["final_obs"][e]
                for k in self.keys:
                    finals[k].append(fo[k])
                if self.labeller is not None:        # an episode's last state starts no transition: no label
                    finals.setdefault(AI_ACTION_KEY, []).append(np.zeros(2, dtype=np.float32))
                final_index.append((t, int(e)))
                ep_returns.append(float(self.ep_return[e]))
                ep_lengths.append(int(self.ep_len[e]))
                self.ep_return[e] = 0.0
                self.ep_len[e] = 0
            self.obs = {k: nobs[k] for k in self.keys}
        self.env_steps += T * E
        final_obs = {k: (np.stack(finals[k]) if finals.get(k) else
                         np.empty((0, *obs_buf[k].shape[2:]), dtype=obs_buf[k].dtype)) for k in obs_buf}
        chunk = TransitionChunk(obs=obs_buf, action=act, reward=rew, terminated=term, truncated=trunc,
                                final_obs=final_obs, final_index=np.array(final_index, dtype=np.int64).reshape(-1, 2),
                                stream_ids=self.stream_ids.copy(), fresh=self.fresh,
                                episode_returns=ep_returns, episode_lengths=ep_lengths, off_policy=off)
        self.fresh = False
        return chunk
