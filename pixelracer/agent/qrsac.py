"""The QR-SAC learner: twin quantile critics with Polyak targets, a fixed entropy temperature.

One `update(batch)` is one gradient step of the critics and then of the actor:

1. target: a' ~ pi(.|s') from the current policy at the n-step bootstrap observation; the target
   critics' quantiles at (s', a'), per sample from the critic with the lower quantile mean (`target_q`
   'mean': their quantile-wise average);
   T = R + gamma^m (Z - alpha log pi(a'|s')) (zero discount after a termination).
2. critics: the quantile Huber loss of each critic's 32 mid-point quantiles against T; Adam; the
   gradients of both critics clipped together to a global norm (10).
3. actor: a ~ pi(.|s) reparameterised; loss mean(alpha log pi(a|s) - min_k mean_i Z_k,i(s, a)); Adam (`actor_q`
   'mean': the average over k instead of the minimum).
4. targets: theta' <- (1 - tau) theta' + tau theta.

5. (optional, `actor_avg_tau` = r > 0) the averaged actor: theta_avg <- theta_avg + r_k (theta - theta_avg)
   with the bias-corrected rate r_k = r / (1 - (1 - r)^k) at update k (`avg_actor_rate`). It is
   the policy that evaluations drive (`make_policy(average=True)`); collection uses the current actor.

The learner's side of the collection interface is `add(chunk)` (into the replay) and
`policy_weights()` (CPU tensors of the actor for collectors, `Policy.load_weights`).
"""
from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from . import losses as L
from .course_noise import perturb_course
from .config import AI_LABEL_ACTIONS, AgentConfig
from .distributions import head_to_distribution, sample_with_log_prob
from .networks import Actor, CourseHead, QuantileCritic, count_parameters, needed_keys
from .replay import AI_ACTION_KEY


def to_tensors(obs: dict[str, np.ndarray], device) -> dict[str, torch.Tensor]:
    """numpy observations -> tensors (images stay uint8 until the encoder)."""
    return {k: torch.as_tensor(np.ascontiguousarray(v), device=device) for k, v in obs.items()}


def build_actor(cfg: AgentConfig, obs_shapes, proprio_names=None) -> Actor:
    return Actor(cfg.variant, cfg.preset, obs_shapes, proprio_names, cfg.distribution, cfg.std_min, cfg.std_max)


class Policy:
    """The acting side: an actor on CPU (or any device) that maps observation batches to actions.

    `act(obs, deterministic)`: obs is a dict of (B, ...) numpy arrays; returns (B, 2) float32.
    Deterministic actions are the distribution's location (the Gaussian mean; evaluation).
    """

    def __init__(self, cfg: AgentConfig, obs_shapes, proprio_names=None, device: str = "cpu", seed: int | None = None):
        self.cfg = cfg
        self.device = torch.device(device)
        self.actor = build_actor(cfg, obs_shapes, proprio_names).to(self.device)
        self.actor.eval()
        self.keys = tuple(self.actor.inputs.keys)
        self.generator = torch.Generator(device=self.device)
        if seed is not None:
            self.generator.manual_seed(seed)

    def load_weights(self, weights: dict[str, torch.Tensor]) -> None:
        self.actor.load_state_dict(weights)

    @torch.no_grad()
    def act(self, obs: dict[str, np.ndarray], deterministic: bool = False, noise: np.ndarray | None = None) -> np.ndarray:
        """noise: optional (B, 2) uniform(0, 1) values that drive the sample (the collector's temporally
        correlated exploration noise); each action's marginal distribution is the policy's either way."""
        t = to_tensors({k: obs[k] for k in self.keys}, self.device)
        dist = self.actor(t)
        u = None if noise is None else torch.as_tensor(noise, dtype=torch.float32, device=self.device)
        a = dist.mode if deterministic else dist.sample(self.generator, u)
        return a.cpu().numpy().astype(np.float32)

    def driver(self, deterministic: bool = True):
        """A single-observation callable obs -> action (the flying-lap protocol's driver)."""
        def drive(obs: dict[str, np.ndarray]) -> np.ndarray:
            return self.act({k: np.asarray(obs[k])[None] for k in self.keys}, deterministic)[0]
        return drive


def avg_actor_rate(r: float, k: int) -> float:
    """The averaged actor's step size at its k-th update (k >= 1): r / (1 - (1 - r)^k).

    This is an exponential moving average with Adam-style bias correction: the average weighs the
    actors of steps 1..k by (1 - r)^(k - j), normalised, and gives the initial (random) actor no
    weight. The rate is 1 at the first update and falls to r (a plain Polyak average) after a few
    times 1/r updates, so a short run's average is not dragged back toward the initial weights."""
    return min(1.0, r / (1.0 - (1.0 - r) ** k))


def _adam(params, lr: float) -> torch.optim.Adam:
    """Adam, the fused implementation (one kernel for all parameters; the same update rule) where
    this torch build has it for the device."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, lr=lr)


def _polyak(target: nn.Module, source: nn.Module, tau: float) -> None:
    with torch.no_grad():
        tp = list(target.parameters())
        sp = list(source.parameters())
        torch._foreach_mul_(tp, 1.0 - tau)
        torch._foreach_add_(tp, sp, alpha=tau)


class QRSAC:
    """The learner. obs_shapes: {key: shape} of the env's observation; proprio_names: the env's."""

    def __init__(self, cfg: AgentConfig, obs_shapes: dict[str, tuple[int, ...]], proprio_names=None,
                 device: str = "cpu", seed: int | None = None):
        if seed is not None:
            torch.manual_seed(seed)
        self.cfg = cfg
        self.device = torch.device(device)
        self.obs_shapes = {k: tuple(v) for k, v in obs_shapes.items()}
        self.proprio_names = list(proprio_names) if proprio_names is not None else None
        self.keys = needed_keys(cfg.variant)
        self.actor = build_actor(cfg, self.obs_shapes, self.proprio_names).to(self.device)
        self.critics = nn.ModuleList([QuantileCritic(cfg.variant, cfg.preset, self.obs_shapes, self.proprio_names,
                                                     cfg.n_quantiles, cfg.value_scale, cfg.critic_layer_norm,
                                                     cfg.critic_hidden)
                                      for _ in range(2)]).to(self.device)
        self.target_critics = copy.deepcopy(self.critics)
        for p in self.target_critics.parameters():
            p.requires_grad_(False)
        self.avg_actor = copy.deepcopy(self.actor) if cfg.actor_avg_tau > 0 else None
        if self.avg_actor is not None:
            for p in self.avg_actor.parameters():
                p.requires_grad_(False)
        self.actor_opt = _adam(self.actor.parameters(), cfg.actor_lr)
        self.critic_opt = _adam(self.critics.parameters(), cfg.critic_lr)
        self.course_head, self.course_head_opt = self._build_course_head()
        self.taus = L.midpoint_taus(cfg.n_quantiles, device=self.device)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(0 if seed is None else seed)
        self.grad_steps = 0
        self.teacher: Actor | None = None
        self.extra_teachers: list[Actor] = []

    def _build_course_head(self) -> tuple[CourseHead | None, torch.optim.Adam | None]:
        """The auxiliary course head and its optimiser when `aux_course_weight` > 0 (else None, None)."""
        if self.cfg.aux_course_weight <= 0:
            return None, None
        if self.actor.inputs.encoder is None or "course" not in self.keys:
            raise ValueError(f"aux_course_weight {self.cfg.aux_course_weight} trains the actor's image encoder to "
                             f"predict the course points: it needs an image actor (agent vision or symmetric, this "
                             f"is {self.cfg.variant!r}) and course points in the replay (agent vision, whose "
                             f"critic reads them; it stores {list(self.keys)})")
        head = CourseHead(self.actor.inputs.width, self.obs_shapes["course"][0]).to(self.device)
        return head, _adam(head.parameters(), self.cfg.actor_lr)

    # ---- teacher-student ----
    def set_teacher(self, teacher_actor: Actor, extra: Sequence[Actor] = ()) -> None:
        """A frozen actor (a privileged agent's) whose deterministic actions on the batch's
        observations the actor is distilled toward (`AgentConfig.distil_weight`). The replay of a
        vision agent stores the course points for its critic, so the teacher labels every sampled
        state, including the ones the student itself drove into (DAgger through the replay).

        extra: further teachers. Each state's label is then the action, among all the teachers', that
        the critics value highest (a Q-filter), so a student of teachers that are fast in different
        corners can learn each corner from the faster one."""
        frozen = []
        for actor in (teacher_actor, *extra):
            missing = [k for k in actor.inputs.keys if k not in self.keys]
            if missing:
                raise ValueError(f"the teacher reads {missing}, which this agent's replay does not store "
                                 f"(it stores {list(self.keys)})")
            actor = actor.to(self.device).eval()
            for p in actor.parameters():
                p.requires_grad_(False)
            frozen.append(actor)
        self.teacher, self.extra_teachers = frozen[0], frozen[1:]

    @torch.no_grad()
    def teacher_labels(self, obs: dict) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The distillation labels of a batch (B, A): the teacher's actions, or with extra teachers the
        Q-filtered choice among theirs (and the chosen teacher's index per state; None with one)."""
        if not self.extra_teachers:
            return self.teacher(obs).mode, None
        actions = torch.stack([t(obs).mode for t in (self.teacher, *self.extra_teachers)])
        values = torch.stack([L.combine_critic_means(*(c(obs, a).mean(dim=1) for c in self.critics),
                                                     how=self.cfg.actor_q) for a in actions])
        return L.q_filtered_labels(actions, values)

    def init_critics_from(self, learner_state: dict) -> None:
        """Start the critics and target critics from another learner's (the teacher's: same inputs,
        same sizes), so the student's actor learns from a critic that already knows the task."""
        try:
            self.critics.load_state_dict(learner_state["critics"])
            self.target_critics.load_state_dict(learner_state["target_critics"])
        except RuntimeError as exc:
            raise ValueError("the teacher's critics do not fit this agent's (same preset, quantiles, "
                             f"--critic-hidden and --critic-layer-norm needed): {exc}") from None

    # ---- sizes ----
    def critic_widths(self) -> tuple[int, ...]:
        """The critics' hidden layer widths."""
        return tuple(m.out_features for m in self.critics[0].head if isinstance(m, nn.Linear))[:-1]

    def parameter_counts(self) -> dict[str, int]:
        return {"actor": count_parameters(self.actor), "critic": count_parameters(self.critics[0]),
                "total_trained": count_parameters(self.actor) + count_parameters(self.critics)}

    # ---- the collection interface ----
    def policy_weights(self, average: bool = False) -> dict[str, torch.Tensor]:
        """The actor's weights as CPU tensors (for `Policy.load_weights` on a collector).

        average: the averaged actor's instead (the evaluated policy; the current actor's when the
        learner keeps no average)."""
        actor = self.avg_actor if average and self.avg_actor is not None else self.actor
        return {k: v.detach().to("cpu", copy=True) for k, v in actor.state_dict().items()}

    def make_policy(self, device: str = "cpu", seed: int | None = None, average: bool = False) -> Policy:
        """A `Policy` with the current actor, or with the averaged one (`average=True`, what is evaluated)."""
        pol = Policy(self.cfg, self.obs_shapes, self.proprio_names, device, seed)
        pol.load_weights(self.policy_weights(average))
        return pol

    def set_lr_scale(self, scale: float) -> None:
        """Set both learning rates to `scale` times the configured ones (a schedule's current value)."""
        opts = [(self.actor_opt, self.cfg.actor_lr), (self.critic_opt, self.cfg.critic_lr)]
        if self.course_head_opt is not None:
            opts.append((self.course_head_opt, self.cfg.actor_lr))
        for opt, base in opts:
            for group in opt.param_groups:
                group["lr"] = base * scale

    # ---- learning ----
    def _batch_to_device(self, batch: dict):
        dev = self.device
        obs = to_tensors(batch["obs"], dev)
        nxt = to_tensors(batch["next_obs"], dev)
        a = torch.as_tensor(batch["action"], device=dev, dtype=torch.float32)
        R = torch.as_tensor(batch["returns"], device=dev, dtype=torch.float32) * self.cfg.reward_scale
        disc = torch.as_tensor(batch["discount"], device=dev, dtype=torch.float32)
        return obs, a, R, disc, nxt

    def _actor_view(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The batch as the actor's update sees it: the course points from a randomly displaced car
        when `actor_course_noise_*` is set (agent/course_noise.py), else the batch itself."""
        cfg = self.cfg
        if not cfg.has_actor_course_noise:
            return obs
        course = perturb_course(obs["course"], cfg.actor_course_noise_lat, cfg.actor_course_noise_long,
                                cfg.actor_course_noise_yaw, self.generator)
        return {**obs, "course": course}

    def update(self, batch: dict) -> dict[str, float]:
        """One gradient step on a replay batch; returns scalar metrics."""
        cfg = self.cfg
        obs, a, R, disc, nxt = self._batch_to_device(batch)
        # 1. target
        with torch.no_grad():
            next_a, next_logp = sample_with_log_prob(self.actor(nxt), self.generator)
            z1t, z2t = (c(nxt, next_a) for c in self.target_critics)
            target = L.critic_target(R, disc, L.combine_target_quantiles(z1t, z2t, cfg.target_q), next_logp, cfg.alpha)
        # 2. critics
        z1, z2 = (c(obs, a) for c in self.critics)
        critic_loss = (L.quantile_huber_loss(z1, target, self.taus, cfg.huber_kappa)
                       + L.quantile_huber_loss(z2, target, self.taus, cfg.huber_kappa))
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        critic_gn = nn.utils.clip_grad_norm_(self.critics.parameters(), cfg.critic_grad_clip)
        self.critic_opt.step()
        # 3. actor (critic parameters frozen for this pass)
        for p in self.critics.parameters():
            p.requires_grad_(False)
        raw, features = self.actor.raw_and_features(self._actor_view(obs))
        dist = head_to_distribution(raw, self.actor.distribution, self.actor.std_min, self.actor.std_max)
        new_a, logp = sample_with_log_prob(dist, self.generator)
        q = L.combine_critic_means(*(c(obs, new_a).mean(dim=1) for c in self.critics), how=cfg.actor_q)
        actor_loss = L.actor_loss(logp, q, cfg.alpha)
        raw_sq = (raw * raw).mean()
        loss = actor_loss + cfg.pre_tanh_reg * raw_sq if cfg.pre_tanh_reg > 0 else actor_loss
        distil_w = cfg.distil_weight_at(self.grad_steps) if self.teacher is not None else 0.0
        distil = None
        if distil_w > 0:
            teacher_a, teacher_choice = self.teacher_labels(obs)
            distil = L.distillation_loss(dist.mode, teacher_a)
            loss = loss + distil_w * q.detach().abs().mean() * distil
        bc_w = cfg.demo_bc_weight_at(self.grad_steps) if "demo" in batch else 0.0
        bc = None
        if bc_w > 0:
            rows = torch.as_tensor(batch["demo"], device=self.device)
            if bool(rows.any()):
                bc = L.distillation_loss(dist.mode[rows], a[rows])
                loss = loss + bc_w * q.detach().abs().mean() * bc
        ai_w = cfg.ai_label_weight_at(self.grad_steps) if AI_ACTION_KEY in obs else 0.0
        ai_mse = None
        if ai_w > 0:
            cols = list(AI_LABEL_ACTIONS[cfg.ai_label_action])
            ai_mse = L.distillation_loss(dist.mode[:, cols], obs[AI_ACTION_KEY][:, cols])
            loss = loss + ai_w * q.detach().abs().mean() * ai_mse
        aux = None
        if self.course_head is not None:
            aux = self.course_head.loss(features, obs["course"])
            loss = loss + cfg.aux_course_weight * q.detach().abs().mean() * aux
            self.course_head_opt.zero_grad(set_to_none=True)
        self.actor_opt.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.actor_grad_clip > 0:
            actor_gn = nn.utils.clip_grad_norm_(self.actor.parameters(), cfg.actor_grad_clip)
        else:
            actor_gn = nn.utils.get_total_norm([p.grad for p in self.actor.parameters() if p.grad is not None])
        self.actor_opt.step()
        if self.course_head_opt is not None:
            self.course_head_opt.step()
        for p in self.critics.parameters():
            p.requires_grad_(True)
        # 4. targets (and 5. the averaged actor)
        _polyak(self.target_critics, self.critics, cfg.tau)
        if self.avg_actor is not None:
            _polyak(self.avg_actor, self.actor, avg_actor_rate(cfg.actor_avg_tau, self.grad_steps + 1))
        self.grad_steps += 1
        with torch.no_grad():
            spread = (z1[:, -1] - z1[:, 0]).mean()
            return {
                "critic_loss": float(critic_loss), "actor_loss": float(actor_loss),
                "q_mean": float(z1.mean()), "target_mean": float(target.mean()),
                "quantile_spread": float(spread), "log_prob": float(logp.mean()),
                "entropy_estimate": float(-logp.mean()),
                "policy_scale": float(dist.scale.mean()), "critic_grad_norm": float(critic_gn),
                "actor_grad_norm": float(actor_gn), "actor_pre_tanh_abs_max": float(raw.abs().max()),
                **({"distil_mse": float(distil), "distil_weight": distil_w} if distil is not None else {}),
                **({"distil_first_teacher_share": float((teacher_choice == 0).float().mean())}
                   if distil is not None and teacher_choice is not None else {}),
                **({"demo_bc_mse": float(bc), "demo_bc_weight": bc_w} if bc is not None else {}),
                **({"ai_label_mse": float(ai_mse), "ai_label_weight": ai_w} if ai_mse is not None else {}),
                **({"aux_course_mse": float(aux)} if aux is not None else {}),
            }

    # ---- checkpoints ----
    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critics": self.critics.state_dict(),
                "target_critics": self.target_critics.state_dict(), "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict(), "grad_steps": self.grad_steps,
                "generator": self.generator.get_state(),
                **({"avg_actor": self.avg_actor.state_dict()} if self.avg_actor is not None else {}),
                **({"course_head": self.course_head.state_dict(), "course_head_opt": self.course_head_opt.state_dict()}
                   if self.course_head is not None else {})}

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critics.load_state_dict(state["critics"])
        self.target_critics.load_state_dict(state["target_critics"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        self.grad_steps = int(state["grad_steps"])
        if self.avg_actor is not None:   # a checkpoint from before the average existed starts it at the actor
            self.avg_actor.load_state_dict(state.get("avg_actor", state["actor"]))
        if self.course_head is not None and "course_head" in state:   # else a fresh head (a run that adds it)
            self.course_head.load_state_dict(state["course_head"])
            self.course_head_opt.load_state_dict(state["course_head_opt"])
        if "generator" in state:
            try:
                self.generator.set_state(state["generator"].cpu() if hasattr(state["generator"], "cpu") else state["generator"])
            except RuntimeError:
                pass  # a checkpoint from another device kind: keep this generator


def critic_input_width(cfg: AgentConfig, obs_shapes) -> int:
    """Width of the critic's first layer input (course 531 + proprio 17 + action 2 = 550 for vision)."""
    c = QuantileCritic(cfg.variant, cfg.preset, obs_shapes, None, cfg.n_quantiles)
    return c.head[0].in_features

