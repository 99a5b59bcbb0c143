"""QR-SAC's pieces, one function each (unit-tested on known values in tests/test_agent_losses.py).

Notation: B samples, N quantiles, n-step horizon n, discount gamma.

- `midpoint_taus(N)`: the quantile fractions tau_i = (2 i + 1) / (2 N), i = 0..N-1.
- `quantile_huber_loss(pred, target, taus, kappa)`: QR-DQN's loss. For every pair (i, j) of a
  predicted quantile theta_i and a target sample T_j, u = T_j - theta_i and
  rho(u) = |tau_i - 1{u < 0}| * L_kappa(u) / kappa with the Huber loss
  L_kappa(u) = u^2 / 2 if |u| <= kappa else kappa (|u| - kappa / 2). The loss sums over i,
  averages over j and over the batch.
- `n_step_returns(rewards, terminated, truncated, gamma)`: from a window of n rewards starting at
  the sampled step, R = sum_{k < m} gamma^k r_k where m <= n stops at the first step that ends the
  episode, the bootstrap discount gamma^m (0 when that step was a termination: a time-limit
  truncation bootstraps), and m itself (the bootstrap observation is the one m steps later).
- `select_lower_mean(z1, z2)`: per sample, the quantiles of the twin critic whose mean is lower.
- `critic_target(returns, discount, next_quantiles, next_log_prob, alpha)`:
  R + discount * (Z(s', a') - alpha * log pi(a'|s')), a' drawn from the current policy.
- `entropy_term(log_prob, alpha)`: alpha * log pi (the actor loss's entropy part, per sample).
- `actor_loss(log_prob, q, alpha)`: mean(alpha * log pi(a|s) - Q(s, a)), Q the lower of the twin
  critics' quantile means.
- `distillation_loss(student, teacher)`: mean over the batch of the squared distance between the
  student's and the teacher's deterministic actions (summed over the action dimensions).
"""
from __future__ import annotations

import numpy as np
import torch


def midpoint_taus(n: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """(N,) quantile mid-point fractions (2 i + 1) / (2 N)."""
    return (2 * torch.arange(n, device=device, dtype=dtype) + 1) / (2 * n)


def huber(u: torch.Tensor, kappa: float = 1.0) -> torch.Tensor:
    a = u.abs()
    return torch.where(a <= kappa, 0.5 * u * u, kappa * (a - 0.5 * kappa))


class _QuantileHuberLoss(torch.autograd.Function):
    """QR-DQN's quantile Huber loss with its gradient computed in the same pass.

    Autograd through the textbook form keeps half a dozen (B, N, M) intermediates and runs as many
    element-wise kernels again backwards; on a CPU that was about a third of a privileged gradient step
    (torch.profiler; benchmarks/learner_speed/README.md). The loss is rho(u) = w h(u) / kappa with u = T_j - theta_i,
    w = |tau_i - 1{u < 0}| and, with c = clamp(u, -kappa, kappa), h(u) = c (u - c / 2) (which is u^2 / 2
    inside the threshold and kappa (|u| - kappa / 2) outside), so d rho / d theta_i = -w c / kappa:
    the clamped residual the forward pass needs anyway. Same math as autograd on the textbook form
    (tests/test_agent_losses.py compares both, values and gradients)."""

    @staticmethod
    def forward(ctx, pred, target, taus, kappa, weights):
        b, _ = pred.shape
        m = target.shape[1]
        u = target[:, None, :] - pred[:, :, None]                  # (B, N, M)
        c = u.clamp(-kappa, kappa)
        t = taus[None, :, None].to(pred.dtype)
        w = torch.where(u < 0, 1.0 - t, t)
        h = torch.add(u, c, alpha=-0.5).mul_(c).mul_(w)            # w c (u - c / 2)
        per_sample = h.sum(dim=(1, 2)) / (m * kappa)                # sum over i, mean over j
        grad = (w.mul_(c)).sum(dim=2).mul_(-1.0 / (m * kappa * b))  # d loss / d pred, (B, N)
        if weights is not None:
            per_sample = per_sample * weights
            grad = grad * weights[:, None]
        ctx.save_for_backward(grad)
        return per_sample.mean()

    @staticmethod
    def backward(ctx, grad_out):
        (grad,) = ctx.saved_tensors
        return grad * grad_out, None, None, None, None


def quantile_huber_loss(pred: torch.Tensor, target: torch.Tensor, taus: torch.Tensor, kappa: float = 1.0,
                        weights: torch.Tensor | None = None) -> torch.Tensor:
    """pred (B, N) quantiles, target (B, M) samples (no gradient through it), taus (N,) -> scalar.

    Differentiable in `pred` only (first order), computed by `_QuantileHuberLoss`;
    `quantile_huber_loss_reference` is the same loss written for autograd."""
    if kappa <= 0:
        raise ValueError(f"kappa must be > 0, got {kappa}")
    return _QuantileHuberLoss.apply(pred, target.detach(), taus, float(kappa),
                                    None if weights is None else weights.detach())


def quantile_huber_loss_reference(pred: torch.Tensor, target: torch.Tensor, taus: torch.Tensor, kappa: float = 1.0,
                                  weights: torch.Tensor | None = None) -> torch.Tensor:
    """The textbook form of `quantile_huber_loss` through autograd (what its tests check it against)."""
    target = target.detach()
    u = target[:, None, :] - pred[:, :, None]                      # (B, N, M)
    weight = (taus[None, :, None] - (u < 0).to(pred.dtype)).abs()
    rho = weight * huber(u, kappa) / kappa
    per_sample = rho.mean(dim=2).sum(dim=1)                         # sum over i, mean over j
    if weights is not None:
        per_sample = per_sample * weights
    return per_sample.mean()


def n_step_returns(rewards, terminated, truncated, gamma: float):
    """(B, n) numpy rewards and end flags of the n steps from the sampled one -> (R, discount, m).

    R and the bootstrap discount as float32, m (steps included, 1..n) as int64. Computed in numpy
    on the replay side, where the windows are gathered.
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    term = np.asarray(terminated, dtype=bool)
    done = term | np.asarray(truncated, dtype=bool)
    b, n = rewards.shape
    # alive[k]: step k is still inside the episode (no end among steps 0..k-1)
    ended_before = np.zeros((b, n), dtype=bool)
    ended_before[:, 1:] = np.cumsum(done[:, :-1], axis=1) > 0
    alive = ~ended_before
    powers = gamma ** np.arange(n)
    R = (rewards * powers * alive).sum(axis=1)
    m = alive.sum(axis=1)                                            # steps included
    last = m - 1
    ended_by_term = term[np.arange(b), last] & alive[np.arange(b), last]
    disc = np.where(ended_by_term, 0.0, gamma ** m)
    return R.astype(np.float32), disc.astype(np.float32), m.astype(np.int64)


def select_lower_mean(z1: torch.Tensor, z2: torch.Tensor) -> torch.Tensor:
    """(B, N) x 2 -> (B, N): per sample, the critic whose quantile mean is lower (ties: z1)."""
    pick2 = z2.mean(dim=1, keepdim=True) < z1.mean(dim=1, keepdim=True)
    return torch.where(pick2, z2, z1)


def combine_target_quantiles(z1: torch.Tensor, z2: torch.Tensor, how: str = "lower") -> torch.Tensor:
    """(B, N) x 2 -> (B, N): the twin target critics' quantiles combined into the target's: per sample
    the critic with the lower mean (`lower`, the paper's) or their quantile-wise average (`mean`, still a
    non-decreasing quantile function when both are sorted)."""
    if how == "lower":
        return select_lower_mean(z1, z2)
    if how == "mean":
        return 0.5 * (z1 + z2)
    raise ValueError(f"unknown target combination {how!r}; allowed: lower, mean")


def combine_critic_means(q1: torch.Tensor, q2: torch.Tensor, how: str = "min") -> torch.Tensor:
    """(B,) x 2 -> (B,): the twin critics' mean values combined for the actor's loss: their
    elementwise minimum (`min`, SAC's clipped double Q) or their average (`mean`)."""
    if how == "min":
        return torch.minimum(q1, q2)
    if how == "mean":
        return 0.5 * (q1 + q2)
    raise ValueError(f"unknown critic combination {how!r}; allowed: min, mean")


def critic_target(returns: torch.Tensor, discount: torch.Tensor, next_quantiles: torch.Tensor,
                  next_log_prob: torch.Tensor, alpha: float) -> torch.Tensor:
    """(B,), (B,), (B, N), (B,) -> (B, N) soft n-step distributional target (no gradient)."""
    soft = next_quantiles - alpha * next_log_prob[:, None]
    return (returns[:, None] + discount[:, None] * soft).detach()


def entropy_term(log_prob: torch.Tensor, alpha: float) -> torch.Tensor:
    """Per-sample alpha * log pi(a|s): minimising it maximises alpha * entropy."""
    return alpha * log_prob


def actor_loss(log_prob: torch.Tensor, q: torch.Tensor, alpha: float) -> torch.Tensor:
    """mean(alpha * log pi(a|s) - Q(s, a)) over the batch."""
    return (entropy_term(log_prob, alpha) - q).mean()


def distillation_loss(student_action: torch.Tensor, teacher_action: torch.Tensor) -> torch.Tensor:
    """(B, A) x 2 -> scalar mean_b sum_a (student - teacher)^2 (no gradient into the teacher)."""
    d = student_action - teacher_action.detach()
    return (d * d).sum(dim=-1).mean()


def q_filtered_labels(teacher_actions: torch.Tensor, teacher_values: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(K, B, A), (K, B) -> (B, A), (B,): for each state, the action of the teacher whose action the
    critics value highest, and that teacher's index (a Q-filter over K teachers; ties go to the first)."""
    if teacher_actions.dim() != 3 or teacher_values.shape != teacher_actions.shape[:2]:
        raise ValueError(f"teacher_actions must be (K, B, A) and teacher_values (K, B); got "
                         f"{tuple(teacher_actions.shape)} and {tuple(teacher_values.shape)}")
    choice = teacher_values.argmax(dim=0)
    labels = teacher_actions.gather(0, choice[None, :, None].expand(1, *teacher_actions.shape[1:]))[0]
    return labels.detach(), choice
