"""TD3's target, losses and update schedule, checked against computation by hand in numpy."""

import numpy as np
import pytest
import torch

from eecl_lite import TD3, RunConfig, TD3Config
from eecl_lite.replay_buffer import Batch

LOW, HIGH = np.array([-2.0, -1.0], dtype=np.float32), np.array([2.0, 3.0], dtype=np.float32)


def np_mlp(seq, x):
    """Forward pass of an nn.Sequential of Linear/ReLU layers, in float64 numpy."""
    for layer in seq:
        if isinstance(layer, torch.nn.Linear):
            x = x @ layer.weight.detach().double().numpy().T + layer.bias.detach().double().numpy()
        else:
            x = np.maximum(x, 0.0)
    return x


def np_actor(actor, s):
    scale, bias = (HIGH - LOW) / 2, (HIGH + LOW) / 2
    return bias + scale * np.tanh(np_mlp(actor.net, s))


def tiny_agent(**overrides):
    torch.manual_seed(0)
    cfg = TD3Config(hidden_sizes=(5, 4), **overrides)
    return TD3(3, LOW, HIGH, cfg)


def tiny_batch(n=6):
    g = np.random.default_rng(0)
    f = lambda *shape: torch.as_tensor(g.normal(size=shape), dtype=torch.float32)  # noqa: E731
    not_done = torch.as_tensor([[1.0], [0.0], [1.0], [1.0], [0.0], [1.0]][:n])
    return Batch(f(n, 3), f(n, 2).clamp(-1, 1), f(n, 1), f(n, 3), not_done)


@pytest.mark.parametrize("sigma,c", [(0.2, 0.5), (1.0, 0.1)])  # the second clips nearly every draw
def test_target_is_clipped_double_q_with_clipped_smoothing_noise(sigma, c):
    agent, batch = tiny_agent(policy_noise=sigma, noise_clip=c), tiny_batch()
    torch.manual_seed(123)
    y = agent.target_q(batch).double().numpy()
    torch.manual_seed(123)
    eps = torch.randn_like(batch.action).double().numpy()
    noise = np.clip(eps * sigma, -c, c) * (HIGH - LOW) / 2
    s2 = batch.next_state.double().numpy()
    a2 = np.clip(np_actor(agent.actor_target, s2) + noise, LOW, HIGH)
    sa2 = np.concatenate([s2, a2], axis=1)
    q_min = np.minimum(np_mlp(agent.critic_target.q1_net, sa2), np_mlp(agent.critic_target.q2_net, sa2))
    want = batch.reward.double().numpy() + 0.99 * batch.not_done.double().numpy() * q_min
    np.testing.assert_allclose(y, want, rtol=1e-5, atol=1e-5)


def test_terminal_transition_target_is_the_reward_alone():
    agent, batch = tiny_agent(), tiny_batch()
    y = agent.target_q(batch)
    np.testing.assert_allclose(y[1].numpy(), batch.reward[1].numpy())
    np.testing.assert_allclose(y[4].numpy(), batch.reward[4].numpy())


def test_critic_loss_is_sum_of_both_critics_mse():
    agent, batch = tiny_agent(), tiny_batch()
    y = torch.linspace(-1, 1, 6).reshape(6, 1)
    sa = np.concatenate([batch.state.numpy(), batch.action.numpy()], axis=1).astype(np.float64)
    q1, q2 = np_mlp(agent.critic.q1_net, sa), np_mlp(agent.critic.q2_net, sa)
    want = np.mean((q1 - y.numpy()) ** 2) + np.mean((q2 - y.numpy()) ** 2)
    assert agent.critic_loss(batch, y).item() == pytest.approx(want, rel=1e-5)


def test_actor_loss_is_minus_mean_q1_of_the_policy_action():
    agent, batch = tiny_agent(), tiny_batch()
    s = batch.state.double().numpy()
    sa = np.concatenate([s, np_actor(agent.actor, s)], axis=1)
    want = -np.mean(np_mlp(agent.critic.q1_net, sa))
    assert agent.actor_loss(batch).item() == pytest.approx(want, rel=1e-5)


def params(module):
    return [p.detach().clone() for p in module.parameters()]


def same(a, b):
    return all(torch.equal(x, y) for x, y in zip(a, b))


def test_actor_and_targets_move_only_every_policy_freq_updates():
    agent, batch = tiny_agent(policy_freq=2), tiny_batch()
    actor0, critic0, actor_t0, critic_t0 = params(agent.actor), params(agent.critic), params(agent.actor_target), params(agent.critic_target)
    assert agent.update(batch) is None
    assert not same(params(agent.critic), critic0)  # critics learn every step
    assert same(params(agent.actor), actor0) and same(params(agent.actor_target), actor_t0) and same(params(agent.critic_target), critic_t0)
    losses = agent.update(batch)
    assert set(losses) == {"critic_loss", "actor_loss"}
    assert not same(params(agent.actor), actor0) and not same(params(agent.actor_target), actor_t0)
    assert not same(params(agent.critic_target), critic_t0)


def test_soft_update_is_polyak_averaging_with_tau():
    agent = tiny_agent(tau=0.25)
    with torch.no_grad():
        for p in agent.critic.parameters():
            p.add_(1.0)
    before_t, net = params(agent.critic_target), params(agent.critic)
    agent.soft_update()
    for t_old, p, t_new in zip(before_t, net, params(agent.critic_target)):
        torch.testing.assert_close(t_new, 0.25 * p + 0.75 * t_old)


def test_actor_output_respects_asymmetric_action_bounds():
    agent = tiny_agent()
    with torch.no_grad():
        agent.actor.net[-1].bias.fill_(100.0)  # saturate tanh at +1
    np.testing.assert_allclose(agent.select_action(np.zeros(3)), HIGH, rtol=1e-6)
    a = agent.explore(np.zeros(3), np.random.default_rng(0))
    assert np.all(a <= HIGH) and np.all(a >= LOW)


def test_paper_defaults():
    cfg = TD3Config()
    assert cfg.hidden_sizes == (400, 300) and cfg.batch_size == 128 and cfg.buffer_size == 1_000_000
    assert (cfg.actor_lr, cfg.critic_lr, cfg.critic_weight_decay) == (1e-3, 1e-3, 0.005)
    assert (cfg.policy_noise, cfg.noise_clip, cfg.policy_freq, cfg.tau, cfg.discount) == (0.2, 0.5, 2, 0.005, 0.99)
    assert (cfg.start_steps, cfg.expl_noise) == (1000, 0.1)
    agent = TD3(60, -np.ones(7), np.ones(7))
    assert isinstance(agent.critic_optimizer, torch.optim.AdamW) and agent.critic_optimizer.defaults["weight_decay"] == 0.005
    assert type(agent.actor_optimizer) is torch.optim.Adam
    assert agent.critic.q1_net[0].in_features == 67  # state and action enter at the first layer


def test_lean_actor_step_matches_the_plain_autograd_update_bit_for_bit():
    """update() computes gradients of the actor loss for phi only; the result must be exactly what
    a plain loss.backward() over every parameter gives, since the critic's step zeroes its grads."""
    lean, plain = tiny_agent(), tiny_agent()
    batches = [tiny_batch() for _ in range(6)]
    for k, batch in enumerate(batches):
        torch.manual_seed(k)  # the same smoothing noise in both
        lean.update(batch)
        torch.manual_seed(k)
        plain.total_it += 1
        y = plain.target_q(batch)
        plain.critic_optimizer.zero_grad(set_to_none=True)
        plain.critic_loss(batch, y).backward()
        plain.critic_optimizer.step()
        if plain.total_it % plain.config.policy_freq == 0:
            plain.actor_optimizer.zero_grad(set_to_none=True)
            plain.actor_loss(batch).backward()  # also fills the critic's .grad, which is then unused
            plain.actor_optimizer.step()
            plain.soft_update()
    for name in ("actor", "critic", "actor_target", "critic_target"):
        assert same(params(getattr(lean, name)), params(getattr(plain, name))), name


def test_bf16_autocast_is_opt_in_and_runs_the_update_in_bfloat16():
    """The default update enters no autocast; the opt-in one computes every layer of the critic
    and actor losses in bfloat16, keeps weights in float32, and moves them the way the exact
    path does, up to rounding (not bit for bit)."""
    def agent(arithmetic):
        torch.manual_seed(0)
        return TD3(3, LOW, HIGH, TD3Config(hidden_sizes=(64, 64), arithmetic=arithmetic))

    exact, fast = agent("exact"), agent("bf16-autocast")
    assert exact.config.arithmetic == "exact" and same(params(exact.critic), params(fast.critic))
    start = {"exact": params(exact.critic) + params(exact.actor), "bf16": params(fast.critic) + params(fast.actor)}
    seen = {"exact": set(), "bf16": set()}
    for name, agent in (("exact", exact), ("bf16", fast)):
        record = lambda m, i, out, name=name: seen[name].add((type(m).__name__, out.dtype)) and None  # noqa: E731
        for module in (agent.critic.q1_net[0], agent.critic.q2_net[-1], agent.actor.net[0]):
            module.register_forward_hook(record)
        torch.manual_seed(1)
        for _ in range(4):  # two critic steps and two actor steps
            agent.update(tiny_batch())
    assert seen["exact"] == {("Linear", torch.float32)} and seen["bf16"] == {("Linear", torch.bfloat16)}
    end = {"exact": params(exact.critic) + params(exact.actor), "bf16": params(fast.critic) + params(fast.actor)}
    assert all(p.dtype == torch.float32 for p in end["bf16"])
    assert not same(end["exact"], end["bf16"])
    step = {k: torch.cat([(b - a).ravel() for a, b in zip(start[k], end[k])]) for k in start}
    assert torch.nn.functional.cosine_similarity(step["exact"], step["bf16"], dim=0) > 0.9  # the same direction
    with pytest.raises(ValueError, match="arithmetic"):
        TD3Config(arithmetic="fp8")


def _with_subnormal_moments(arithmetic: str) -> TD3:
    """An agent after one update whose optimisers' moments were then set to a few units of the
    smallest subnormal, as a dead unit's end up (benchmarks/late_training.py)."""
    torch.manual_seed(0)
    agent = TD3(3, LOW, HIGH, TD3Config(hidden_sizes=(16, 16), policy_freq=1, arithmetic=arithmetic))
    agent.update(tiny_batch())
    for opt in (agent.actor_optimizer, agent.critic_optimizer):
        for state in opt.state.values():
            state["exp_avg"].fill_(3 * 2.0**-149)
            state["exp_avg_sq"].fill_(300 * 2.0**-149)
    return agent


def _moments(agent: TD3) -> list[torch.Tensor]:
    return [s[k] for opt in (agent.actor_optimizer, agent.critic_optimizer) for s in opt.state.values() for k in ("exp_avg", "exp_avg_sq")]


def test_flush_subnormals_is_opt_in_and_flushes_only_inside_the_optimiser_steps():
    """The exact path keeps subnormal Adam moments (a zero gradient leaves them where they are);
    the opt-in flushes them to zero in its optimiser steps and switches the thread's flush mode off
    again, so numpy and MuJoCo outside the update keep computing subnormals."""
    exact, flushed = _with_subnormal_moments("exact"), _with_subnormal_moments("flush-subnormals")
    for agent in (exact, flushed):
        for p in [*agent.actor.parameters(), *agent.critic.parameters()]:
            p.requires_grad_(False)  # no gradient at all: the moments can only decay
        for opt in (agent.actor_optimizer, agent.critic_optimizer):
            for group in opt.param_groups:
                for p in group["params"]:
                    p.grad = torch.zeros_like(p)
            with agent._optimiser_arithmetic():
                opt.step()
    assert all(bool((m == m.flatten()[0]).all()) and m.flatten()[0] != 0 for m in _moments(exact))  # stuck, never zero
    assert all(bool((m == 0).all()) for m in _moments(flushed))
    tiny = np.float32(2.0**-140)
    assert tiny * np.float32(0.5) != 0 and torch.tensor(2.0**-140) * 0.5 != 0  # the mode was restored


def test_flush_subnormals_gives_the_exact_parameters_where_no_subnormal_arises():
    """On a fresh agent no moment is subnormal, so the opt-in moves the networks exactly as the
    default does; its runs still get their own run ids, since late in a run the moments differ."""
    def trained(arithmetic):
        torch.manual_seed(0)
        agent = TD3(3, LOW, HIGH, TD3Config(hidden_sizes=(64, 64), arithmetic=arithmetic))
        torch.manual_seed(1)
        for _ in range(6):
            agent.update(tiny_batch())
        return agent

    exact, flushed = trained("exact"), trained("flush-subnormals")
    for name in ("actor", "critic", "actor_target", "critic_target"):
        assert same(params(getattr(exact, name)), params(getattr(flushed, name))), name
    base = RunConfig(env="Pendulum-v1", total_steps=100)
    assert base.run_id() != base.replace(arithmetic="flush-subnormals").run_id()  # another arithmetic, another run
