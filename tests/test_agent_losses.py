"""QR-SAC's losses and distributions on known values (pixelracer/agent/losses.py, distributions.py)."""
import math

import numpy as np
import pytest
import torch

from pixelracer.agent import losses as L
from pixelracer.agent.distributions import TanhNormal, TruncatedNormal, head_to_distribution, sample_with_log_prob


def test_midpoint_taus():
    assert torch.allclose(L.midpoint_taus(4), torch.tensor([0.125, 0.375, 0.625, 0.875]))
    t = L.midpoint_taus(32)
    assert t.shape == (32,) and math.isclose(float(t[0]), 1 / 64) and math.isclose(float(t[-1]), 63 / 64)


def test_quantile_huber_known_values():
    # one quantile (tau 0.5) below a target 2 away: |0.5 - 0| * (2 - 0.5) = 0.75
    assert math.isclose(float(L.quantile_huber_loss(torch.tensor([[0.0]]), torch.tensor([[2.0]]), torch.tensor([0.5]))), 0.75)
    # two quantiles around one target inside the quadratic zone: 0.25 * 0.125 + |0.75 - 1| * 0.125
    v = L.quantile_huber_loss(torch.tensor([[0.0, 1.0]]), torch.tensor([[0.5]]), torch.tensor([0.25, 0.75]))
    assert math.isclose(float(v), 0.0625, rel_tol=1e-6)
    # kappa scales the linear zone: u = 3, kappa = 2: 2 * (3 - 1) / 2 = 2; weight |0.9 - 0| = 0.9
    v = L.quantile_huber_loss(torch.tensor([[0.0]]), torch.tensor([[3.0]]), torch.tensor([0.9]), kappa=2.0)
    assert math.isclose(float(v), 1.8, rel_tol=1e-6)
    # over-estimating by 3 with tau 0.9: |0.9 - 1| * 2.5 = 0.25
    v = L.quantile_huber_loss(torch.tensor([[3.0]]), torch.tensor([[0.0]]), torch.tensor([0.9]))
    assert math.isclose(float(v), 0.25, rel_tol=1e-6)


def test_quantile_huber_matches_a_loop():
    g = torch.Generator().manual_seed(0)
    pred, target = torch.randn(3, 4, generator=g) * 2, torch.randn(3, 5, generator=g) * 2
    taus = L.midpoint_taus(4)
    want = 0.0
    for b in range(3):
        s = 0.0
        for i in range(4):
            for j in range(5):
                u = float(target[b, j] - pred[b, i])
                h = 0.5 * u * u if abs(u) <= 1 else abs(u) - 0.5
                s += abs(float(taus[i]) - (u < 0)) * h / 5
        want += s / 3
    assert math.isclose(float(L.quantile_huber_loss(pred, target, taus)), want, rel_tol=1e-5)


@pytest.mark.parametrize("kappa,weighted", [(1.0, False), (0.5, True), (3.0, False)])
def test_quantile_huber_fused_gradient_matches_autograd(kappa, weighted):
    # the loss computes its own gradient: values and gradients must equal autograd on the textbook form,
    # on residuals on both sides of the threshold and of zero
    g = torch.Generator().manual_seed(1)
    pred = (torch.randn(64, 8, generator=g, dtype=torch.float64) * 3).requires_grad_(True)
    target = torch.randn(64, 6, generator=g, dtype=torch.float64) * 3
    weights = torch.rand(64, generator=g, dtype=torch.float64) if weighted else None
    taus = L.midpoint_taus(8, dtype=torch.float64)
    got = L.quantile_huber_loss(pred, target, taus, kappa, weights)
    (g_got,) = torch.autograd.grad(got * 2.5, pred)
    ref_pred = pred.detach().clone().requires_grad_(True)
    want = L.quantile_huber_loss_reference(ref_pred, target, taus, kappa, weights)
    (g_want,) = torch.autograd.grad(want * 2.5, ref_pred)
    assert torch.allclose(got, want, rtol=1e-12, atol=0)
    assert torch.allclose(g_got, g_want, rtol=1e-10, atol=1e-14)
    assert torch.autograd.gradcheck(lambda p: L.quantile_huber_loss(p, target, taus, kappa, weights), (pred,))


def test_quantile_huber_rejects_a_non_positive_threshold():
    with pytest.raises(ValueError, match="kappa"):
        L.quantile_huber_loss(torch.zeros(1, 1), torch.zeros(1, 1), torch.tensor([0.5]), kappa=0.0)


def test_quantile_huber_minimiser_is_the_quantile():
    # the loss of a single quantile against many samples is minimised near the tau-quantile
    samples = torch.linspace(0, 10, 1001)[None, :]
    taus = torch.tensor([0.25])
    grid = torch.linspace(0, 10, 201)
    losses = torch.stack([L.quantile_huber_loss(torch.tensor([[float(x)]]), samples, taus) for x in grid])
    assert abs(float(grid[losses.argmin()]) - 2.5) < 0.6


def test_n_step_returns_no_end():
    R, d, m = L.n_step_returns(np.ones((1, 3)), np.zeros((1, 3), bool), np.zeros((1, 3), bool), 0.5)
    assert np.allclose(R, 1.75) and np.allclose(d, 0.125) and m.tolist() == [3]


def test_n_step_returns_truncation_bootstraps_termination_does_not():
    r = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 5.0, 5.0], [2.0, 1.0, 1.0]])
    term = np.array([[0, 1, 0], [0, 0, 0], [1, 0, 0], [0, 0, 1]], bool)
    trunc = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 0]], bool)
    R, d, m = L.n_step_returns(r, term, trunc, 0.5)
    assert np.allclose(R, [1.5, 1.5, 1.0, 2.75])      # rewards after the end are ignored
    assert np.allclose(d, [0.0, 0.25, 0.0, 0.0])       # truncation: gamma^m; termination: 0
    assert m.tolist() == [2, 2, 1, 3]


def test_n_step_returns_paper_discount():
    R, d, m = L.n_step_returns(np.ones((1, 7)), np.zeros((1, 7), bool), np.zeros((1, 7), bool), 0.9896)
    assert math.isclose(float(d[0]), 0.9896 ** 7, rel_tol=1e-6)
    assert math.isclose(float(R[0]), sum(0.9896 ** k for k in range(7)), rel_tol=1e-6)


def test_twin_critic_picks_lower_mean_per_sample():
    z1 = torch.tensor([[0.0, 2.0], [5.0, 5.0]])   # means 1, 5
    z2 = torch.tensor([[-3.0, 4.0], [1.0, 2.0]])  # means 0.5, 1.5  (lower in both)
    z3 = torch.tensor([[1.0, 2.0], [9.0, 9.0]])   # means 1.5, 9
    assert torch.equal(L.select_lower_mean(z1, z2), z2)
    out = L.select_lower_mean(z3, z1)            # sample 0 from z1 (1 < 1.5), sample 1 from z1 (5 < 9)
    assert torch.equal(out, z1)
    mixed = L.select_lower_mean(torch.tensor([[0.0, 0.0], [9.0, 9.0]]), torch.tensor([[1.0, 1.0], [2.0, 2.0]]))
    assert torch.equal(mixed, torch.tensor([[0.0, 0.0], [2.0, 2.0]]))
    # note: the lower mean is not the element-wise minimum
    assert not torch.equal(L.select_lower_mean(z1, z2), torch.minimum(z1, z2))


def test_target_combines_twin_critics_by_lower_mean_or_quantile_average():
    z1 = torch.tensor([[0.0, 2.0], [5.0, 5.0]])   # means 1, 5
    z2 = torch.tensor([[-3.0, 4.0], [1.0, 2.0]])  # means 0.5, 1.5
    assert torch.equal(L.combine_target_quantiles(z1, z2, "lower"), L.select_lower_mean(z1, z2))
    avg = L.combine_target_quantiles(z1, z2, "mean")
    assert torch.equal(avg, torch.tensor([[-1.5, 3.0], [3.0, 3.5]]))
    assert bool((avg.mean(1) >= L.select_lower_mean(z1, z2).mean(1)).all())   # never more pessimistic
    with pytest.raises(ValueError, match="lower, mean"):
        L.combine_target_quantiles(z1, z2, "max")


def test_actor_combines_twin_critic_means_by_min_or_mean():
    q1, q2 = torch.tensor([1.0, 7.0, -2.0]), torch.tensor([3.0, 5.0, -6.0])
    assert torch.equal(L.combine_critic_means(q1, q2), torch.tensor([1.0, 5.0, -6.0]))      # default: SAC's min
    assert torch.equal(L.combine_critic_means(q1, q2, "mean"), torch.tensor([2.0, 6.0, -4.0]))
    with pytest.raises(ValueError, match="allowed: min, mean"):
        L.combine_critic_means(q1, q2, "max")


def test_critic_target_soft_bootstrap():
    t = L.critic_target(torch.tensor([1.0]), torch.tensor([0.5]), torch.tensor([[2.0, 4.0]]), torch.tensor([-1.0]), 0.01)
    assert torch.allclose(t, torch.tensor([[2.005, 3.005]]))
    t0 = L.critic_target(torch.tensor([1.0]), torch.tensor([0.0]), torch.tensor([[2.0, 4.0]]), torch.tensor([-1.0]), 0.01)
    assert torch.allclose(t0, torch.tensor([[1.0, 1.0]]))


def test_entropy_term_and_actor_loss():
    logp, q = torch.tensor([-1.0, -3.0]), torch.tensor([1.0, 2.0])
    assert torch.allclose(L.entropy_term(logp, 0.01), torch.tensor([-0.01, -0.03]))
    assert math.isclose(float(L.actor_loss(logp, q, 0.01)), -1.52, rel_tol=1e-6)
    assert math.isclose(float(L.actor_loss(logp, q, 0.0)), -1.5, rel_tol=1e-6)


def test_truncated_normal_is_a_density_on_the_interval():
    loc, scale = torch.tensor([[0.7, -0.2]]), torch.tensor([[0.5, 1.5]])
    d = TruncatedNormal(loc, scale)
    xs = torch.linspace(-1, 1, 4001)
    for k in range(2):
        lp = TruncatedNormal(loc[:, k:k + 1].expand(4001, 1), scale[:, k:k + 1].expand(4001, 1)).log_prob(xs[:, None])
        p = torch.exp(lp)
        assert math.isclose(float(torch.trapezoid(p, xs)), 1.0, rel_tol=1e-3)
        h = -float(torch.trapezoid(p * lp, xs))
        hk = TruncatedNormal(loc[:, k:k + 1], scale[:, k:k + 1]).entropy()
        assert math.isclose(float(hk), h, rel_tol=1e-3, abs_tol=1e-3)
    g = torch.Generator().manual_seed(0)
    s = TruncatedNormal(loc.expand(20000, 2), scale.expand(20000, 2)).rsample(g)
    assert float(s.min()) >= -1 and float(s.max()) <= 1
    # the sample mean matches the truncated normal's mean (loc + scale (phi(a) - phi(b)) / Z)
    a, b = (-1 - loc) / scale, (1 - loc) / scale
    phi = lambda x: torch.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)
    mean = loc + scale * (phi(a) - phi(b)) / d.Z
    assert torch.allclose(s.mean(0), mean[0], atol=0.02)
    assert torch.equal(d.mode, loc)


def test_truncated_normal_is_reparameterised():
    loc = torch.tensor([[0.1, 0.2]], requires_grad=True)
    scale = torch.tensor([[0.3, 0.4]], requires_grad=True)
    x = TruncatedNormal(loc, scale).rsample(torch.Generator().manual_seed(1))
    x.sum().backward()
    assert loc.grad is not None and torch.all(torch.isfinite(loc.grad)) and scale.grad is not None


def test_tanh_normal_log_prob_consistent():
    loc, scale = torch.tensor([[0.3, -1.0]]), torch.tensor([[0.4, 0.8]])
    d = TanhNormal(loc, scale)
    x, lp = d.rsample_with_log_prob(torch.Generator().manual_seed(0))
    assert torch.allclose(lp, d.log_prob(x), atol=1e-4)
    assert float(x.abs().max()) < 1


@pytest.mark.parametrize("kind", ["truncated", "tanh"])
def test_head_to_distribution_bounds(kind):
    raw = torch.tensor([[0.0, 0.0, -50.0, 50.0]])
    d = head_to_distribution(raw, kind, 0.02, 2.0)
    assert torch.allclose(d.scale, torch.tensor([[0.02, 2.0]]), rtol=1e-4)
    a, lp = sample_with_log_prob(d)
    assert a.shape == (1, 2) and lp.shape == (1,)
