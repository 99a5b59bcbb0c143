"""Agent configuration: the variant, the network preset and QR-SAC's hyperparameters.

`AgentConfig.from_preset(preset, variant)` gives the paper's hyperparameters for `paper` (the
appendix table 'Training hyperparameters') and CPU-sized ones for `compact` (docs/agent.md).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

VARIANTS = ("vision", "symmetric", "privileged")
PRESETS = ("paper", "compact")
DISTRIBUTIONS = ("truncated", "tanh")
ACTOR_Q = ("min", "mean")
TARGET_Q = ("lower", "mean")
AI_LABEL_ACTIONS = {"both": (0, 1), "steer": (0,), "pedal": (1,)}   # action columns the AI labels pull


def check_choice(kind: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"unknown {kind} {value!r}; allowed: {', '.join(allowed)}")


def _linear_fall(start: float, final: float, steps: int, step: int) -> float:
    """A weight that moves linearly from `start` to `final` over `steps` steps (0 steps: stays at start)."""
    if steps <= 0:
        return start
    return start + min(1.0, step / steps) * (final - start)


@dataclass(frozen=True)
class AgentConfig:
    """Everything that defines an agent (networks + learner), independent of the task.

    The defaults are the paper's (preset `paper`, variant `vision`). Fields the paper does not give
    (Polyak rate, Huber threshold, the bounds of the policy's scale) are marked 'ours'.
    """

    variant: str = "vision"            # vision | symmetric | privileged
    preset: str = "paper"              # paper | compact (network sizes)
    distribution: str = "truncated"    # truncated (the paper's bounded Gaussian on [-1, 1]) | tanh
    batch_size: int = 512
    actor_lr: float = 2.5e-5
    critic_lr: float = 2.5e-5
    critic_grad_clip: float = 10.0     # global norm over both critics' gradients
    actor_grad_clip: float = 0.0       # 0: none (the paper clips only the critic)
    gamma: float = 0.9896
    n_step: int = 7
    n_quantiles: int = 32
    alpha: float = 0.01                # fixed SAC entropy temperature
    tau: float = 0.005                 # ours: Polyak rate of the target critics
    huber_kappa: float = 1.0           # ours: quantile Huber threshold (QR-DQN's 1)
    std_min: float = 0.02              # ours: the policy's scale lies in [std_min, std_max]
    std_max: float = 2.0
    reward_scale: float = 1.0          # rewards are multiplied by this in the learner (1: the env's reward)
    value_scale: float = 1.0           # ours: the critics' last layer is multiplied by this (returns in
                                       # metres reach hundreds; a larger scale lets few Adam steps reach them)
    noise_rho: float = 0.0             # ours: collection's sampling noise is AR(1) across steps with this
                                       # correlation (uniform marginals, so each action is still drawn from the
                                       # policy; 0: independent draws)
    pedal_noise: float = 0.0           # ours (issue 14): std of an extra AR(1) Gaussian added to the pedal of every
                                       # collected action (clipped to [-1, 1]; not the warm-up's): sustained
                                       # throttle and brake deviations, whose value a critic can see where the
                                       # policy's own per-step noise averages out within a step or two (0: none)
    pedal_noise_rho: float = 0.9       # ours: its step-to-step correlation (0.9: about a second at 10 Hz)
    pedal_noise_share: float = 1.0     # ours: the share of each collector's cars whose pedal gets that noise (the
                                       # first round(share x cars)); the others' n-step returns stay free of it
    steer_noise: float = 0.0           # ours (issue 14): std of an extra AR(1) Gaussian added to the steering of
                                       # collected actions (clipped to [-1, 1]; not the warm-up's): sustained
                                       # excursions from the policy's line, from which a student's teacher labels
                                       # the way back (DART-style noise; 0: none)
    steer_noise_rho: float = 0.9       # ours: its step-to-step correlation
    steer_noise_share: float = 1.0     # ours: the share of each collector's cars whose steering gets that noise (the
                                       # last round(share x cars), so that with pedal_noise_share the sets do not
                                       # overlap when the shares add up to 1 or less)
    throttle_probe_rate: float = 0.0   # ours (issue 14): throttle probes: per control step, the chance that a probe car
                                       # not already probing starts holding full throttle (pedal +1; the policy still
                                       # steers) for U{1..throttle_probe_steps} steps, so the critics see what staying
                                       # on the throttle longer through a fast curve or into a braking zone is worth
                                       # (0: none). Collected actions only, not the warm-up's
    throttle_probe_steps: int = 30     # ours: the longest probe in control steps (30: 3 s at 10 Hz)
    throttle_probe_share: float = 1.0  # ours: the share of each collector's cars that probe (the last round(share x
                                       # cars), so that with pedal_noise_share the two sets do not overlap)
    pre_tanh_reg: float = 0.0          # ours: actor loss + pre_tanh_reg * mean(raw^2) over the actor's 4 outputs
                                       # before their tanh (SAC's reference code: 1e-3 on mean and log-std);
                                       # keeps Adam from driving them into saturation (docs/agent.md)
    actor_avg_tau: float = 0.0         # ours: a Polyak average of the actor, theta_avg <- (1 - r) theta_avg + r theta
                                       # after every actor step, is the evaluated policy (0: none, evaluate the
                                       # current actor). Smooths the step-to-step swings of a fast-learning actor.
    critic_layer_norm: bool = False    # ours: LayerNorm after every hidden layer of the critics (RLPD's choice;
                                       # keeps the critics' features bounded at a high learning rate)
    distil_weight: float = 0.0         # ours: teacher-student distillation, actor loss +
                                       # w * mean|Q| * mean((mu_student - mu_teacher)^2); 0: none. mean|Q| (no
                                       # gradient) makes w dimensionless, as TD3+BC scales its behaviour term
    distil_weight_final: float = 0.0   # ours: w falls linearly from distil_weight to this over distil_anneal_steps
    distil_anneal_steps: int = 0       # ours: gradient steps of that fall (0: w stays at distil_weight)
    demo_bc_weight: float = 0.0        # ours: behaviour cloning of the demonstrations in the batch (rows marked
                                       # `demo`), actor loss + w * mean|Q| * mean over them of (mu - a_demo)^2
    demo_bc_steps: int = 0             # ours: w falls linearly to 0 over this many gradient steps (0: constant)
    ai_label_weight: float = 0.0       # ours: DAgger through the replay with the built-in AI as the expert: every
                                       # replayed state carries the AI's action there (obs key `ai_action`, labelled
                                       # at collection), actor loss + w * mean|Q| * mean((mu - a_ai)^2); 0: none
    ai_label_weight_final: float = 0.0  # ours: w falls linearly from ai_label_weight to this over ai_label_steps
    ai_label_steps: int = 0            # ours: gradient steps of that fall (0: w stays at ai_label_weight)
    ai_label_action: str = "both"      # ours: which of the action's parts the AI labels pull: both | steer (the
                                       # AI's line, the pedal left to QR-SAC) | pedal
    aux_course_weight: float = 0.0     # ours (issue 14): an auxiliary head on the image actor's input features
                                       # predicts the course points (CourseHead), actor loss + w * mean|Q| * its
                                       # mean squared error, so the encoder learns the road ahead from the critic's
                                       # privileged view (needs an image actor and course points in the replay; 0: none)
    actor_course_noise_lat: float = 0.0   # ours (issue 14): a privileged actor's update sees its course points from a
                                       # car displaced by a random error per sample (agent/course_noise.py), the
                                       # critics the exact ones: std of the lateral offset (m; 0: none). A teacher
                                       # that is not sure where it is keeps the margins its vision student needs
    actor_course_noise_long: float = 0.0  # ours: std of that error's longitudinal offset (m)
    actor_course_noise_yaw: float = 0.0   # ours: std of that error's heading (degrees)
    critic_hidden: tuple[int, ...] | None = None  # ours (issue 14): the critics' hidden layer widths instead of
                                       # the preset's (compact: (256, 256)); None: the preset's
    actor_q: str = "min"               # how the actor's loss combines the twin critics' means: min (SAC's and the
                                       # paper's) | mean (ours, issue 14: less pessimism where the critics
                                       # disagree, which is where the policy has rarely driven); the critics'
                                       # target is `target_q`'s
    target_q: str = "lower"            # the critics' target from the twin target critics: lower (per sample the
                                       # critic with the lower quantile mean, the paper's) | mean (ours, issue 14:
                                       # their quantile-wise average, less pessimism compounded through the target)

    def __post_init__(self):
        check_choice("agent variant", self.variant, VARIANTS)
        check_choice("preset", self.preset, PRESETS)
        check_choice("distribution", self.distribution, DISTRIBUTIONS)
        check_choice("actor_q", self.actor_q, ACTOR_Q)
        check_choice("target_q", self.target_q, TARGET_Q)
        check_choice("ai_label_action", self.ai_label_action, tuple(AI_LABEL_ACTIONS))
        if self.critic_hidden is not None:
            hidden = tuple(int(h) for h in self.critic_hidden)
            if not hidden or any(h < 1 for h in hidden):
                raise ValueError(f"critic_hidden must be one or more layer widths >= 1, got {self.critic_hidden}")
            object.__setattr__(self, "critic_hidden", hidden)   # a list from a saved config becomes a tuple
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma}")
        if self.n_step < 1:
            raise ValueError(f"n_step must be >= 1 control step, got {self.n_step}")
        if self.n_quantiles < 1:
            raise ValueError(f"n_quantiles must be >= 1, got {self.n_quantiles}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"tau must lie in (0, 1], got {self.tau}")
        if not 0.0 < self.std_min < self.std_max:
            raise ValueError("need 0 < std_min < std_max")
        if not 0.0 <= self.noise_rho < 1.0:
            raise ValueError(f"noise_rho must lie in [0, 1), got {self.noise_rho}")
        if not (math.isfinite(self.pedal_noise) and self.pedal_noise >= 0.0):
            raise ValueError(f"pedal_noise must be a finite std >= 0, got {self.pedal_noise}")
        if not 0.0 < self.pedal_noise_share <= 1.0:
            raise ValueError(f"pedal_noise_share must lie in (0, 1], got {self.pedal_noise_share}")
        if not 0.0 <= self.pedal_noise_rho < 1.0:
            raise ValueError(f"pedal_noise_rho must lie in [0, 1), got {self.pedal_noise_rho}")
        if not (math.isfinite(self.steer_noise) and self.steer_noise >= 0.0):
            raise ValueError(f"steer_noise must be a finite std >= 0, got {self.steer_noise}")
        if not 0.0 < self.steer_noise_share <= 1.0:
            raise ValueError(f"steer_noise_share must lie in (0, 1], got {self.steer_noise_share}")
        if not 0.0 <= self.steer_noise_rho < 1.0:
            raise ValueError(f"steer_noise_rho must lie in [0, 1), got {self.steer_noise_rho}")
        if not (math.isfinite(self.throttle_probe_rate) and 0.0 <= self.throttle_probe_rate <= 1.0):
            raise ValueError(f"throttle_probe_rate must be a per-step probability in [0, 1], got {self.throttle_probe_rate}")
        if self.throttle_probe_steps < 1:
            raise ValueError(f"throttle_probe_steps must be >= 1 control step, got {self.throttle_probe_steps}")
        if not 0.0 < self.throttle_probe_share <= 1.0:
            raise ValueError(f"throttle_probe_share must lie in (0, 1], got {self.throttle_probe_share}")
        if not 0.0 <= self.actor_avg_tau <= 1.0:
            raise ValueError(f"actor_avg_tau must lie in [0, 1], got {self.actor_avg_tau}")
        for name in ("distil_weight", "distil_weight_final", "demo_bc_weight", "ai_label_weight",
                     "ai_label_weight_final", "aux_course_weight"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite weight >= 0, got {v}")
        for name in ("actor_course_noise_lat", "actor_course_noise_long", "actor_course_noise_yaw"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite std >= 0, got {v}")
        if self.has_actor_course_noise and self.variant != "privileged":
            raise ValueError(f"actor_course_noise_* perturbs the course points the actor reads; only the privileged "
                             f"agent's actor reads them (this is {self.variant!r})")
        if self.distil_anneal_steps < 0 or self.demo_bc_steps < 0 or self.ai_label_steps < 0:
            raise ValueError("distil_anneal_steps, demo_bc_steps and ai_label_steps must be >= 0")
        if self.pre_tanh_reg < 0:
            raise ValueError(f"pre_tanh_reg must be >= 0, got {self.pre_tanh_reg}")
        for name in ("actor_lr", "critic_lr"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0")

    @classmethod
    def from_preset(cls, preset: str = "paper", variant: str = "vision", **overrides) -> "AgentConfig":
        """The preset's defaults, with `overrides` (None values are ignored)."""
        check_choice("preset", preset, PRESETS)
        base: dict = {"preset": preset, "variant": variant}
        if preset == "compact":
            # Far fewer gradient steps fit in a CPU budget than the paper's 24M, so the compact preset
            # learns faster per step (docs/agent.md, 'Hyperparameters').
            base.update(batch_size=256, actor_lr=3e-4, critic_lr=3e-4, tau=0.005, value_scale=10.0,
                        std_min=0.1, pre_tanh_reg=1e-3, actor_avg_tau=0.001)
        base.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**base)

    @property
    def has_actor_course_noise(self) -> bool:
        """Whether the actor's updates see perturbed course points (any actor_course_noise_* > 0)."""
        return max(self.actor_course_noise_lat, self.actor_course_noise_long, self.actor_course_noise_yaw) > 0

    def distil_weight_at(self, grad_step: int) -> float:
        """The distillation weight at gradient step `grad_step` of the student (0-based)."""
        return _linear_fall(self.distil_weight, self.distil_weight_final, self.distil_anneal_steps, grad_step)

    def demo_bc_weight_at(self, grad_step: int) -> float:
        """The demonstration behaviour-cloning weight at gradient step `grad_step` (0-based)."""
        if self.demo_bc_steps <= 0:
            return self.demo_bc_weight
        return self.demo_bc_weight * max(0.0, 1.0 - grad_step / self.demo_bc_steps)

    def ai_label_weight_at(self, grad_step: int) -> float:
        """The weight of the built-in AI's labels at gradient step `grad_step` (0-based)."""
        return _linear_fall(self.ai_label_weight, self.ai_label_weight_final, self.ai_label_steps, grad_step)

    def replace(self, **changes) -> "AgentConfig":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
