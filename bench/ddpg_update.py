"""DDPG update throughput in Python PyTorch, the reference for `cargo bench --bench ddpg_update`.

The same update as pipeline/src/agent/ddpg.rs: actor and critic MLPs of 3 x 256 ReLU layers,
batch 256, obs 10 / goal 3 / action 4 (FetchReach-sized), a clamped TD target from the target
networks, one critic Adam step, one actor Adam step (with the action L2 penalty), and a polyak
move of both targets. Run with `make bench-python` (it installs a full torch in .venv-bench).
"""
import sys
import time

import torch
from torch import nn

OBS, GOAL, ACT, HIDDEN, BATCH = 10, 3, 4, 256, 256
GAMMA, POLYAK, L2 = 0.98, 0.95, 1.0
WARMUP, UPDATES = 50, 500


def mlp(inp, out):
    layers, width = [], inp
    for _ in range(3):
        layers += [nn.Linear(width, HIDDEN), nn.ReLU()]
        width = HIDDEN
    layers.append(nn.Linear(width, out))
    return nn.Sequential(*layers)


def main():
    threads = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    actor, critic = mlp(OBS + GOAL, ACT), mlp(OBS + GOAL + ACT, 1)
    actor_t, critic_t = mlp(OBS + GOAL, ACT), mlp(OBS + GOAL + ACT, 1)
    actor_t.load_state_dict(actor.state_dict())
    critic_t.load_state_dict(critic.state_dict())
    a_opt = torch.optim.Adam(actor.parameters(), lr=1e-3)
    c_opt = torch.optim.Adam(critic.parameters(), lr=1e-3)
    o, o2 = torch.randn(BATCH, OBS), torch.randn(BATCH, OBS)
    g = torch.randn(BATCH, GOAL)
    a = torch.rand(BATCH, ACT) * 2 - 1
    r = -(torch.rand(BATCH, 1) > 0.1).float()

    def update():
        x, x2 = torch.cat([o, g], 1), torch.cat([o2, g], 1)
        with torch.no_grad():
            a2 = torch.tanh(actor_t(x2))
            y = (r + GAMMA * critic_t(torch.cat([x2, a2], 1))).clamp(-1.0 / (1.0 - GAMMA), 0.0)
        c_loss = (critic(torch.cat([x, a], 1)) - y).pow(2).mean()
        c_opt.zero_grad()
        c_loss.backward()
        c_opt.step()
        pi = torch.tanh(actor(x))
        a_loss = -critic(torch.cat([x, pi], 1)).mean() + L2 * pi.pow(2).mean()
        a_opt.zero_grad()
        a_loss.backward()
        a_opt.step()
        with torch.no_grad():
            for net, tgt in ((actor, actor_t), (critic, critic_t)):
                for p, t in zip(net.parameters(), tgt.parameters()):
                    t.lerp_(p, 1.0 - POLYAK)

    for _ in range(WARMUP):
        update()
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(UPDATES):
            update()
        best = min(best, (time.perf_counter() - t0) / UPDATES)
    print(f"python-pytorch {torch.__version__} threads={threads}: {best * 1e3:.3f} ms/update (best of 3 x {UPDATES})")


if __name__ == "__main__":
    main()
