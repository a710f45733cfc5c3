"""What the logs of returns cannot show: how good the critics' values are, and how many units died.

At the steps a run's ``mechanism_at`` names (evaluation steps), two small logs are written; both
only read the agent and the replay buffer and draw from no stream of the run, so they change no
number the run computes.

* ``q_probe.csv``: for each evaluation episode j (its initial state s_0^j is fixed by the
  evaluation's seeded resets, so the probe states are the same at every step), the twin critics'
  Q_theta1(s_0, pi(s_0)) and Q_theta2(s_0, pi(s_0)) beside the discounted return
  G_0 = sum_t gamma^t r_t that the noise-free policy then collected (environment reward only,
  truncated at the horizon, so G_0 falls short of the infinite-horizon value by at most
  gamma^H r_max / (1 - gamma): 4.9 at H = 300 with gamma = 0.99, 0.7 at H = 500). The critics were
  trained on r + r_e, so early in an EECL run their values include the bonus.
* ``dead_units.csv``: for each hidden layer of the actor and of both critics, how many ReLU units
  output 0 on every one of a probe batch of stored transitions (drawn by a generator seeded by
  (run seed, step), the buffer's own states and actions): a unit that is 0 on all of them gets no
  gradient from such states.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from eecl_lite.replay_buffer import ReplayBuffer
from eecl_lite.td3 import TD3

__all__ = ["Q_PROBE_COLUMNS", "DEAD_UNIT_COLUMNS", "PROBE_BATCH", "q_probe_rows", "dead_unit_rows", "discounted_return"]

Q_PROBE_COLUMNS = ["step", "probe", "q1", "q2", "mc_return"]
DEAD_UNIT_COLUMNS = ["step", "network", "layer", "units", "dead"]
#: Transitions in the dead-unit probe batch (fewer while the buffer holds fewer).
PROBE_BATCH = 1024


def discounted_return(rewards: Sequence[float], discount: float) -> float:
    """sum_t discount^t r_t."""
    r = np.asarray(rewards, dtype=np.float64)
    return float(np.sum(r * discount ** np.arange(len(r))))


@torch.no_grad()
def q_probe_rows(agent: TD3, trace: Sequence[tuple[np.ndarray, list[float]]], discount: float, step: int) -> list[dict[str, Any]]:
    """One row per evaluation episode: the critics at (s_0, pi(s_0)) and the return that followed."""
    if not trace:
        return []
    s0 = torch.as_tensor(np.stack([obs for obs, _ in trace]), dtype=torch.float32)
    q1, q2 = agent.critic(s0, agent.actor(s0))
    return [{"step": step, "probe": j, "q1": float(q1[j, 0]), "q2": float(q2[j, 0]), "mc_return": discounted_return(rewards, discount)}
            for j, (_, rewards) in enumerate(trace)]  # fmt: skip


def _hidden_relu_outputs(net: nn.Sequential, x: torch.Tensor) -> list[torch.Tensor]:
    """The output of each ReLU of an ``mlp`` on input ``x``."""
    outs = []
    for layer in net:
        x = layer(x)
        if isinstance(layer, nn.ReLU):
            outs.append(x)
    return outs


@torch.no_grad()
def dead_unit_rows(agent: TD3, buffer: ReplayBuffer, step: int, seed: int) -> list[dict[str, Any]]:
    """Per network and hidden layer, the units that output 0 on every transition of the probe batch."""
    size = len(buffer)
    if size == 0:
        return []
    idx = np.random.default_rng([seed, step]).integers(0, size, size=min(PROBE_BATCH, size))
    state = torch.as_tensor(buffer.state[idx], dtype=torch.float32)
    action = torch.as_tensor(buffer.action[idx], dtype=torch.float32)
    sa = torch.cat([state, action], dim=1)
    rows = []
    for network, net, x in (("actor", agent.actor.net, state), ("q1", agent.critic.q1_net, sa), ("q2", agent.critic.q2_net, sa)):
        for layer, out in enumerate(_hidden_relu_outputs(net, x), start=1):
            rows.append({"step": step, "network": network, "layer": layer, "units": int(out.shape[1]), "dead": int((out.amax(dim=0) <= 0).sum())})
    return rows
