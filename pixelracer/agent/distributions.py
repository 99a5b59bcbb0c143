"""The policy's action distributions on [-1, 1], both reparameterised (`rsample`).

- `TruncatedNormal`: the paper's bounded Gaussian (the appendix calls it truncated): a Gaussian
  with location `loc` in [-1, 1] and scale `scale`, restricted to [low, high] and renormalised.
  Sampling is by the inverse CDF, x = loc + scale * Phi^-1(Phi(a) + u (Phi(b) - Phi(a))), which is
  differentiable in loc and scale.
- `TanhNormal`: a Gaussian squashed by tanh (SAC's usual choice), an option.

Both are diagonal over the action dimensions; `log_prob` returns the sum over the last axis.
`head_to_distribution` turns the actor's 4 raw outputs (2 for the location, 2 for the scale) into one.
"""
from __future__ import annotations

import math

import torch

_SQRT2 = math.sqrt(2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_EPS = 1e-6


def _phi(x: torch.Tensor) -> torch.Tensor:          # standard normal density
    return torch.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


def _Phi(x: torch.Tensor) -> torch.Tensor:          # standard normal CDF
    return 0.5 * (1.0 + torch.erf(x / _SQRT2))


class TruncatedNormal:
    """N(loc, scale^2) restricted to [low, high]."""

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, low: float = -1.0, high: float = 1.0):
        self.loc, self.scale, self.low, self.high = loc, scale, low, high
        self.a = (low - loc) / scale
        self.b = (high - loc) / scale
        self.Phi_a, self.Phi_b = _Phi(self.a), _Phi(self.b)
        self.Z = (self.Phi_b - self.Phi_a).clamp_min(_EPS)
        self.log_Z = torch.log(self.Z)

    def rsample(self, generator: torch.Generator | None = None, u: torch.Tensor | None = None) -> torch.Tensor:
        """u: uniform(0, 1) noise of the loc's shape to use instead of fresh draws (correlated exploration)."""
        if u is None:
            u = torch.rand(self.loc.shape, dtype=self.loc.dtype, device=self.loc.device, generator=generator)
        p = (self.Phi_a + u * self.Z).clamp(_EPS, 1.0 - _EPS)
        x = self.loc + self.scale * _SQRT2 * torch.erfinv(2.0 * p - 1.0)
        return x.clamp(self.low, self.high)

    def sample(self, generator: torch.Generator | None = None, u: torch.Tensor | None = None) -> torch.Tensor:
        with torch.no_grad():
            return self.rsample(generator, u)

    def log_prob(self, x: torch.Tensor) -> torch.Tensor:
        z = (x - self.loc) / self.scale
        lp = -0.5 * z * z - _LOG_SQRT_2PI - torch.log(self.scale) - self.log_Z
        return lp.sum(-1)

    def entropy(self) -> torch.Tensor:
        """Exact entropy, summed over action dimensions."""
        a, b = self.a, self.b
        # a*phi(a) -> 0 as a -> -inf; guard the products of inf * 0
        a_phi = torch.where(torch.isfinite(a), a * _phi(a), torch.zeros_like(a))
        b_phi = torch.where(torch.isfinite(b), b * _phi(b), torch.zeros_like(b))
        h = 0.5 * math.log(2.0 * math.pi * math.e) + torch.log(self.scale) + self.log_Z + (a_phi - b_phi) / (2.0 * self.Z)
        return h.sum(-1)

    @property
    def mode(self) -> torch.Tensor:
        """The deterministic (evaluation) action: the location, clipped to the bounds."""
        return self.loc.clamp(self.low, self.high)


class TanhNormal:
    """tanh(N(loc, scale^2)); log_prob includes the change of variables."""

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor):
        self.loc, self.scale = loc, scale

    def rsample_with_log_prob(self, generator: torch.Generator | None = None,
                              u: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        if u is None:
            eps = torch.randn(self.loc.shape, dtype=self.loc.dtype, device=self.loc.device, generator=generator)
        else:   # the standard normal quantile of the given uniform noise
            eps = _SQRT2 * torch.erfinv(2.0 * u.clamp(_EPS, 1.0 - _EPS) - 1.0)
        pre = self.loc + self.scale * eps
        x = torch.tanh(pre)
        lp = -0.5 * eps * eps - _LOG_SQRT_2PI - torch.log(self.scale)
        # log(1 - tanh(u)^2) computed stably: 2 (log 2 - u - softplus(-2u))
        lp = lp - 2.0 * (math.log(2.0) - pre - torch.nn.functional.softplus(-2.0 * pre))
        return x, lp.sum(-1)

    def rsample(self, generator: torch.Generator | None = None, u: torch.Tensor | None = None) -> torch.Tensor:
        return self.rsample_with_log_prob(generator, u)[0]

    def sample(self, generator: torch.Generator | None = None, u: torch.Tensor | None = None) -> torch.Tensor:
        with torch.no_grad():
            return self.rsample(generator, u)

    def log_prob(self, x: torch.Tensor) -> torch.Tensor:
        x = x.clamp(-1.0 + _EPS, 1.0 - _EPS)
        pre = torch.atanh(x)
        z = (pre - self.loc) / self.scale
        lp = -0.5 * z * z - _LOG_SQRT_2PI - torch.log(self.scale) - torch.log1p(-x * x)
        return lp.sum(-1)

    @property
    def mode(self) -> torch.Tensor:
        return torch.tanh(self.loc)


def scale_from_tanh(t: torch.Tensor, std_min: float, std_max: float) -> torch.Tensor:
    """Map a tanh output in [-1, 1] to a scale in [std_min, std_max], linearly in log-scale."""
    lo, hi = math.log(std_min), math.log(std_max)
    return torch.exp(lo + 0.5 * (hi - lo) * (t + 1.0))


def head_to_distribution(raw: torch.Tensor, kind: str, std_min: float, std_max: float):
    """The actor's raw (B, 2 * A) output -> a distribution over (B, A) actions.

    truncated (the paper): location = tanh(raw[:, :A]) and scale from tanh(raw[:, A:]) (the table's
    '4 units, tanh'); tanh: the pre-squash location is raw[:, :A] itself.
    """
    a = raw.shape[-1] // 2
    scale = scale_from_tanh(torch.tanh(raw[..., a:]), std_min, std_max)
    if kind == "truncated":
        return TruncatedNormal(torch.tanh(raw[..., :a]), scale)
    if kind == "tanh":
        return TanhNormal(raw[..., :a], scale)
    raise ValueError(f"unknown distribution {kind!r}; allowed: truncated, tanh")


def sample_with_log_prob(dist, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """A reparameterised sample and its log-probability (summed over action dimensions)."""
    if isinstance(dist, TanhNormal):
        return dist.rsample_with_log_prob(generator)
    x = dist.rsample(generator)
    return x, dist.log_prob(x)
