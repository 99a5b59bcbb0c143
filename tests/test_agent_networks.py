"""Network shapes per preset and variant; the paper preset matches the appendix table."""
import numpy as np
import pytest
import torch

from pixelracer.agent import QRSAC, AgentConfig, Policy
from pixelracer.agent.networks import Actor, ImageEncoder, QuantileCritic, count_parameters, needed_keys

SHAPES = {"image": (64, 64, 3), "proprio": (17,), "course": (531,)}


def _obs(b=3, keys=("image", "proprio", "course")):
    g = torch.Generator().manual_seed(0)
    o = {"image": torch.randint(0, 256, (b, 64, 64, 3), dtype=torch.uint8, generator=g),
         "proprio": torch.randn(b, 17, generator=g), "course": torch.randn(b, 531, generator=g) * 20}
    return {k: o[k] for k in keys}


def test_paper_preset_is_the_table():
    enc = ImageEncoder((64, 64, 3), (64, 128, 256, 512), 4, (2, 2, 2, 2), 128)
    x = torch.zeros(1, 3, 64, 64)
    sides = []
    for layer in enc.convs:
        x = layer(x)
        if isinstance(layer, torch.nn.Conv2d):
            sides.append(tuple(x.shape[1:]))
            assert layer.kernel_size == (4, 4) and layer.stride == (2, 2)
    assert sides == [(64, 32, 32), (128, 16, 16), (256, 8, 8), (512, 4, 4)]
    actor = Actor("vision", "paper", SHAPES)
    lin = [m for m in actor.head if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in lin] == [(145, 2048), (2048, 2048), (2048, 2048), (2048, 2048), (2048, 4)]
    assert actor.inputs.encoder.fc[1].out_features == 128
    critic = QuantileCritic("vision", "paper", SHAPES, n_quantiles=32)
    lin = [m for m in critic.head if isinstance(m, torch.nn.Linear)]
    # course 531 + proprio 17 + action 2 (docs/agent.md: the table lists the course part)
    assert [(m.in_features, m.out_features) for m in lin] == [(550, 2048), (2048, 2048), (2048, 2048), (2048, 2048), (2048, 32)]
    assert all(isinstance(m, torch.nn.ReLU) for m in critic.head[1:-1:2])


@pytest.mark.parametrize("variant", ["vision", "symmetric", "privileged"])
@pytest.mark.parametrize("preset", ["compact", "paper"])
def test_shapes_per_preset_and_variant(variant, preset):
    actor = Actor(variant, preset, SHAPES)
    critic = QuantileCritic(variant, preset, SHAPES, n_quantiles=32)
    obs = _obs()
    d = actor(obs)
    a = d.rsample()
    assert a.shape == (3, 2) and float(a.detach().abs().max()) <= 1.0
    assert actor.raw(obs).shape == (3, 4)
    assert critic(obs, a).shape == (3, 32)
    assert (actor.inputs.encoder is not None) == (variant != "privileged")
    assert (critic.inputs.encoder is not None) == (variant == "symmetric")
    assert ("course" in critic.inputs.keys) == (variant != "symmetric")


def test_compact_is_much_smaller():
    for v in ("vision", "privileged"):
        paper = count_parameters(Actor(v, "paper", SHAPES)) + count_parameters(QuantileCritic(v, "paper", SHAPES))
        compact = count_parameters(Actor(v, "compact", SHAPES)) + count_parameters(QuantileCritic(v, "compact", SHAPES))
        assert compact * 20 < paper


def test_variants_read_only_their_inputs():
    assert needed_keys("privileged") == ("proprio", "course")
    assert needed_keys("symmetric") == ("image", "proprio")
    assert needed_keys("vision") == ("image", "proprio", "course")
    with pytest.raises(ValueError, match="missing \\['image'\\]"):
        Actor("vision", "compact", {"proprio": (17,), "course": (531,)})
    # the vision actor never looks at the course points
    actor = Actor("vision", "compact", SHAPES)
    o1, o2 = _obs(), _obs()
    o2["course"] = o2["course"] * 0 + 1e3
    assert torch.equal(actor.raw(o1), actor.raw(o2))


def test_unknown_names_are_clear_errors():
    with pytest.raises(ValueError, match="unknown agent variant 'pixels'"):
        AgentConfig.from_preset("compact", "pixels")
    with pytest.raises(ValueError, match="unknown preset 'huge'"):
        AgentConfig.from_preset("huge", "vision")


def test_paper_hyperparameters():
    c = AgentConfig.from_preset("paper")
    assert (c.batch_size, c.actor_lr, c.critic_lr, c.critic_grad_clip, c.gamma, c.n_step, c.n_quantiles, c.alpha) == \
        (512, 2.5e-5, 2.5e-5, 10.0, 0.9896, 7, 32, 0.01)
    assert c.distribution == "truncated"


@pytest.mark.parametrize("variant", ["vision", "privileged", "symmetric"])
def test_learner_update_and_policy(variant):
    cfg = AgentConfig.from_preset("compact", variant, batch_size=8)
    learner = QRSAC(cfg, SHAPES, seed=0)
    rng = np.random.default_rng(0)
    obs = {k: v.numpy() for k, v in _obs(8).items()}
    batch = {"obs": obs, "next_obs": obs, "action": rng.uniform(-1, 1, (8, 2)).astype(np.float32),
             "returns": np.ones(8, np.float32), "discount": np.full(8, 0.9, np.float32)}
    before = [p.detach().clone() for p in learner.target_critics.parameters()]
    m = learner.update(batch)
    assert np.isfinite(m["critic_loss"]) and np.isfinite(m["actor_loss"]) and m["critic_grad_norm"] >= 0
    after = list(learner.target_critics.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(before, after))   # Polyak moved the targets
    pol = learner.make_policy()
    a1 = pol.act(obs, deterministic=True)
    a2 = pol.act(obs, deterministic=True)
    assert a1.shape == (8, 2) and np.array_equal(a1, a2)
    one = pol.driver()({k: v[0] for k, v in obs.items()})
    assert one.shape == (2,)
    assert isinstance(pol, Policy)


def test_actor_q_mean_changes_only_the_actor_step_where_the_critics_disagree():
    """`actor_q` is the actor's combination of the twin critics; the critic step is the same."""
    obs = {k: v.numpy() for k, v in _obs(8, ("proprio", "course")).items()}
    batch = {"obs": obs, "next_obs": obs, "action": np.random.default_rng(1).uniform(-1, 1, (8, 2)).astype(np.float32),
             "returns": np.ones(8, np.float32), "discount": np.full(8, 0.9, np.float32)}
    learners = {how: QRSAC(AgentConfig.from_preset("compact", "privileged", batch_size=8, actor_q=how), SHAPES, seed=0)
                for how in ("min", "mean")}
    for how, learner in learners.items():
        with torch.no_grad():     # make the twin critics disagree: shift the second one's output by +100
            learner.critics[1].head[-1].bias += 100.0 / learner.critics[1].value_scale
        learners[how] = (learner, learner.update(batch))
    (lmin, mmin), (lmean, mmean) = learners["min"], learners["mean"]
    assert mmin["critic_loss"] == pytest.approx(mmean["critic_loss"])
    assert mmin["actor_loss"] != pytest.approx(mmean["actor_loss"])    # mean sees Q about 50 higher
    assert mmean["actor_loss"] < mmin["actor_loss"] - 10.0
    with pytest.raises(ValueError, match="actor_q"):
        AgentConfig.from_preset("compact", "privileged", actor_q="max")


def test_target_q_mean_raises_the_critics_target_where_the_target_critics_disagree():
    """`target_q` changes the critics' target: with the target critics 100 apart, `mean` sits 50 above `lower`."""
    obs = {k: v.numpy() for k, v in _obs(8, ("proprio", "course")).items()}
    batch = {"obs": obs, "next_obs": obs, "action": np.zeros((8, 2), np.float32),
             "returns": np.ones(8, np.float32), "discount": np.full(8, 0.9, np.float32)}
    metrics = {}
    for how in ("lower", "mean"):
        learner = QRSAC(AgentConfig.from_preset("compact", "privileged", batch_size=8, target_q=how), SHAPES, seed=0)
        with torch.no_grad():     # the second target critic 100 above the first
            learner.target_critics[1].head[-1].bias += 100.0 / learner.target_critics[1].value_scale
        metrics[how] = learner.update(batch)
    # the lower target is the first critic's; the mean is 45 (0.9 x 50) above it: a larger critic loss
    assert metrics["mean"]["critic_loss"] > metrics["lower"]["critic_loss"] + 10.0
    with pytest.raises(ValueError, match="target_q"):
        AgentConfig.from_preset("compact", "privileged", target_q="upper")


def test_critic_gradients_are_clipped():
    cfg = AgentConfig.from_preset("compact", "privileged", batch_size=16, critic_grad_clip=1e-3)
    learner = QRSAC(cfg, SHAPES, seed=0)
    obs = {k: v.numpy() for k, v in _obs(16, ("proprio", "course")).items()}
    batch = {"obs": obs, "next_obs": obs, "action": np.zeros((16, 2), np.float32),
             "returns": np.full(16, 1e4, np.float32), "discount": np.zeros(16, np.float32)}
    m = learner.update(batch)
    assert m["critic_grad_norm"] > 1e-3            # reported before clipping
    # the gradients the critic optimiser stepped with: one global norm over both critics
    total = torch.sqrt(sum((p.grad ** 2).sum() for p in learner.critics.parameters() if p.grad is not None))
    assert float(total) <= 1e-3 * 1.0001


def test_averaged_actor_rate_is_bias_corrected():
    from pixelracer.agent.qrsac import avg_actor_rate
    assert avg_actor_rate(0.25, 1) == 1.0                                  # the first update copies the actor
    assert avg_actor_rate(0.25, 2) == pytest.approx(0.25 / (1 - 0.75 ** 2))
    assert avg_actor_rate(0.001, 100_000) == pytest.approx(0.001)          # a plain Polyak average later


def test_averaged_actor_is_a_polyak_average_and_learning_rates_scale():
    from pixelracer.agent.qrsac import avg_actor_rate
    cfg = AgentConfig.from_preset("compact", "privileged", batch_size=8, actor_avg_tau=0.25)
    learner = QRSAC(cfg, SHAPES, seed=0)
    obs = {k: v.numpy() for k, v in _obs(8, ("proprio", "course")).items()}
    batch = {"obs": obs, "next_obs": obs, "action": np.zeros((8, 2), np.float32),
             "returns": np.ones(8, np.float32), "discount": np.full(8, 0.9, np.float32)}
    learner.set_lr_scale(0.5)
    assert learner.actor_opt.param_groups[0]["lr"] == pytest.approx(0.5 * cfg.actor_lr)
    assert learner.critic_opt.param_groups[0]["lr"] == pytest.approx(0.5 * cfg.critic_lr)
    learner.update(batch)
    floats = [k for k, v in learner.actor.state_dict().items() if v.dtype.is_floating_point]
    first = {k: v.clone() for k, v in learner.actor.state_dict().items()}
    assert all(torch.equal(learner.avg_actor.state_dict()[k], first[k]) for k in floats)
    learner.update(batch)
    cur = learner.actor.state_dict()
    rate = avg_actor_rate(0.25, 2)
    moved = False
    for k in floats:
        v = learner.avg_actor.state_dict()[k]
        assert torch.allclose(v, first[k] + rate * (cur[k] - first[k]), atol=1e-6)
        moved |= not torch.equal(v, cur[k])
    assert moved                                                   # the average lags the actor
    avg_w, cur_w = learner.policy_weights(average=True), learner.policy_weights()
    assert any(not torch.equal(avg_w[k], cur_w[k]) for k in avg_w)
    # without an average, `average=True` falls back to the actor itself
    plain = QRSAC(AgentConfig.from_preset("compact", "privileged", batch_size=8, actor_avg_tau=0.0), SHAPES, seed=0)
    assert plain.avg_actor is None and "avg_actor" not in plain.state_dict()
    assert all(torch.equal(a, b) for a, b in zip(plain.policy_weights(True).values(), plain.policy_weights().values()))


def test_critic_hidden_widths_override_the_presets():
    cfg = AgentConfig.from_preset("compact", "privileged", critic_hidden=[512, 512, 512])
    assert cfg.critic_hidden == (512, 512, 512)                       # a saved config's list becomes a tuple
    learner = QRSAC(cfg, SHAPES, seed=0)
    assert learner.critic_widths() == (512, 512, 512)
    assert QRSAC(AgentConfig.from_preset("compact", "privileged"), SHAPES, seed=0).critic_widths() == (256, 256)
    z = learner.critics[0](_obs(4, ("proprio", "course")), torch.zeros(4, 2))
    assert z.shape == (4, 32)
    for bad in ((), (512, 0)):
        with pytest.raises(ValueError, match="critic_hidden must be"):
            AgentConfig.from_preset("compact", "privileged", critic_hidden=bad)


def _batch(b=8, seed=0):
    rng = np.random.default_rng(seed)
    obs = {k: v.numpy() for k, v in _obs(b).items()}
    return {"obs": obs, "next_obs": obs, "action": rng.uniform(-1, 1, (b, 2)).astype(np.float32),
            "returns": np.ones(b, np.float32), "discount": np.full(b, 0.9, np.float32)}


def test_course_head_loss_is_the_mean_squared_error_in_the_critics_scaled_units():
    from pixelracer.agent.networks import CourseHead
    from pixelracer.agent.normalization import course_scale
    head = CourseHead(81, 531)
    course = torch.randn(2, 531) * 20
    features = torch.randn(2, 81)
    with torch.no_grad():
        expected = ((head.net(features) - course / torch.as_tensor(course_scale(531))) ** 2).mean().item()
        assert head.loss(features, course).item() == pytest.approx(expected)
    last = head.net[-1]
    with torch.no_grad():                        # a head that outputs the scaled course of the first sample
        last.weight.zero_()
        last.bias.copy_(course[0] / torch.as_tensor(course_scale(531)))
        assert head.loss(features[:1], course[:1]).item() == pytest.approx(0.0, abs=1e-10)


def test_aux_course_head_trains_the_encoder_and_stays_out_of_the_policy():
    batch = _batch()
    plain = QRSAC(AgentConfig.from_preset("compact", "vision", batch_size=8), SHAPES, seed=0)
    aux = QRSAC(AgentConfig.from_preset("compact", "vision", batch_size=8, aux_course_weight=1.0), SHAPES, seed=0)
    assert plain.course_head is None and aux.course_head is not None
    m_plain, m_aux = plain.update(batch), aux.update(batch)
    assert "aux_course_mse" not in m_plain and np.isfinite(m_aux["aux_course_mse"])
    assert m_plain["critic_loss"] == pytest.approx(m_aux["critic_loss"])      # the critics' step is untouched
    enc_plain, enc_aux = (list(l.actor.inputs.encoder.parameters()) for l in (plain, aux))
    assert any(not torch.allclose(a, b) for a, b in zip(enc_plain, enc_aux))   # the head's loss reached the CNN
    first = m_aux["aux_course_mse"]
    for _ in range(30):
        last = aux.update(batch)["aux_course_mse"]
    assert last < 0.5 * first                                                  # it learns the course points
    assert set(aux.policy_weights()) == set(plain.policy_weights())           # the policy is the actor alone
    state = aux.state_dict()
    again = QRSAC(AgentConfig.from_preset("compact", "vision", batch_size=8, aux_course_weight=1.0), SHAPES, seed=1)
    again.load_state_dict(state)
    for a, b in zip(again.course_head.parameters(), aux.course_head.parameters()):
        assert torch.equal(a, b)
    again.set_lr_scale(0.5)
    assert again.course_head_opt.param_groups[0]["lr"] == pytest.approx(0.5 * again.cfg.actor_lr)


@pytest.mark.parametrize("variant", ["privileged", "symmetric"])
def test_aux_course_head_needs_an_image_actor_and_the_course_in_the_replay(variant):
    with pytest.raises(ValueError, match="aux_course_weight 1.0 trains the actor's image encoder"):
        QRSAC(AgentConfig.from_preset("compact", variant, batch_size=8, aux_course_weight=1.0), SHAPES, seed=0)
    with pytest.raises(ValueError, match="aux_course_weight must be a finite weight >= 0"):
        AgentConfig.from_preset("compact", "vision", aux_course_weight=-1.0)
