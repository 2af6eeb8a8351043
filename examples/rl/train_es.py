"""Train a shared swarm policy with evolution strategies and compare it with the rule-based swarm.

The default task is the study's follow-the-leader (docs/model.md section 5.6) under the visual
model: N agents, a leader wandering at random, ``steps`` iterations. Every agent runs the same
policy on its own observation (``swarmcomm.env``, docs/model.md section 11): its own state, its
K nearest members of N_i and, when the leader is in N_i, the leader's offset and heading in the
agent's frame. The action is the agent's heading change, a = tanh(theta . [obs, 1]) in
[-1, 1] (max_turn a); theta = 0 flies straight ahead. The reward is 1 per iteration with the
leader in N_i, so the return is ASTK (docs/model.md section 11.4). ``--task``, ``--model``,
``--action weight`` (a = sigmoid(theta . [obs, 1]), theta = 0 being the rule itself) and
``--metric`` train on any other task.

The learner is OpenAI's evolution strategies (Salimans et al. 2017): antithetic Gaussian
perturbations of theta, centred-rank fitness shaping, Adam on the estimated gradient. A
generation's population is one batch of the vector environment (every member on the same
training seeds: common random numbers), so a whole generation is one batched episode.

Every ``--eval-every`` generations the current theta is evaluated on held-out seeds; the
rule-based swarm (the plain swarming rules and the task's pull, ``simulate_batch``) runs on
the same seeds and configuration. The curve (the metric against generation, the rule-based
mean as a line with its 95 % interval) is written to ``--out`` and the numbers are printed.
About two minutes on 2 cores::

    python examples/rl/train_es.py --out es_follow.png
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmcomm.env import SwarmVectorEnv
from swarmcomm.env.core import resolve_config
from swarmcomm.simulate import simulate_batch

EVAL_SEED = 1_000_000  # held-out seeds start here; training seeds are below


def policy(obs: np.ndarray, thetas: np.ndarray, action: str) -> np.ndarray:
    """Every agent's action [B, N] from its observation [B, N, D]; trial b's agents share
    thetas[b] [D + 1]: tanh (turn) or sigmoid (weight) of a linear function."""
    z = np.einsum("bnd,bd->bn", obs.astype(np.float64), thetas[:, :-1]) + thetas[:, -1:]
    return np.tanh(z) if action == "turn" else 1.0 / (1.0 + np.exp(-z))


def episode(envs: SwarmVectorEnv, thetas: np.ndarray, seeds: list[int],
            metric: str) -> np.ndarray:
    """One episode per trial, trial b driven by thetas[b]; -> the metric of each trial [B]."""
    obs, _ = envs.reset(seed=seeds)
    while True:
        obs, _, _, trunc, info = envs.step(policy(obs, thetas, envs.core.action))
        if trunc.all():
            return info["metrics"][metric]


class Adam:
    """Adam (Kingma & Ba 2015) on a parameter vector, ascending."""

    def __init__(self, dim: int, lr: float) -> None:
        self.m, self.v, self.t, self.lr = np.zeros(dim), np.zeros(dim), 0, lr

    def step(self, grad: np.ndarray) -> np.ndarray:
        self.t += 1
        self.m = 0.9 * self.m + 0.1 * grad
        self.v = 0.999 * self.v + 0.001 * grad ** 2
        mh, vh = self.m / (1 - 0.9 ** self.t), self.v / (1 - 0.999 ** self.t)
        return self.lr * mh / (np.sqrt(vh) + 1e-8)


def centred_ranks(f: np.ndarray) -> np.ndarray:
    r = np.empty(len(f))
    r[np.argsort(f)] = np.arange(len(f))
    return r / (len(f) - 1) - 0.5


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--task", default="follow")
    ap.add_argument("--model", default="visual")
    ap.add_argument("--action", default="turn", choices=("turn", "weight"))
    ap.add_argument("--metric", default="ASTK", help="the metric the return accumulates "
                    "(docs/model.md section 11.4) and the curve shows")
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--pairs", type=int, default=12, help="antithetic pairs per generation")
    ap.add_argument("--seeds", type=int, default=2, help="training seeds per generation")
    ap.add_argument("--eval-seeds", type=int, default=32)
    ap.add_argument("--eval-every", type=int, default=10)
    ap.add_argument("--sigma", type=float, default=0.3)
    ap.add_argument("--lr", type=float, default=0.1)
    ap.add_argument("--k", type=int, default=4, help="neighbour slots per agent")
    ap.add_argument("--N", type=int, default=30)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--out", default="es_curve.png")
    args = ap.parse_args()
    start = time.perf_counter()
    cfg = resolve_config(args.task, args.model, {"N": args.N, "steps": args.steps})
    pop = 2 * args.pairs
    opts = dict(config=cfg, k=args.k, action=args.action)
    train = SwarmVectorEnv(args.task, num_envs=pop * args.seeds, **opts)
    evals = SwarmVectorEnv(args.task, num_envs=args.eval_seeds, **opts)
    dim = train.single_observation_space.shape[1] + 1
    eval_seeds = [EVAL_SEED + j for j in range(args.eval_seeds)]

    rule = np.array([r.metrics[args.metric] for r in simulate_batch(cfg, eval_seeds)])
    rule_mean, rule_ci = rule.mean(), 1.96 * rule.std(ddof=1) / np.sqrt(len(rule))
    print(f"rule-based swarm (simulate, {len(rule)} held-out seeds): {args.metric} "
          f"{rule_mean:.2f} +- {rule_ci:.2f}")

    def evaluate(theta: np.ndarray) -> np.ndarray:
        return episode(evals, np.tile(theta, (args.eval_seeds, 1)), eval_seeds, args.metric)

    rng = np.random.default_rng(0)
    theta = np.zeros(dim)
    opt = Adam(dim, args.lr)
    curve: list[tuple[int, float, float]] = []
    train_curve: list[float] = []
    for gen in range(args.generations + 1):
        if gen % args.eval_every == 0 or gen == args.generations:
            got = evaluate(theta)
            curve.append((gen, got.mean(), 1.96 * got.std(ddof=1) / np.sqrt(len(got))))
            print(f"generation {gen:3d}: held-out {args.metric} {got.mean():7.2f} +- "
                  f"{curve[-1][2]:.2f} ({time.perf_counter() - start:.0f} s)", flush=True)
        if gen == args.generations:
            break
        eps = rng.standard_normal((args.pairs, dim))
        members = np.concatenate([theta + args.sigma * eps, theta - args.sigma * eps])
        seeds = [gen * args.seeds + s for s in range(args.seeds)]
        # Trial m * seeds + s: member m on training seed s (every member sees the same seeds).
        got = episode(train, np.repeat(members, args.seeds, axis=0), seeds * pop, args.metric)
        fit = got.reshape(pop, args.seeds).mean(axis=1)
        train_curve.append(fit.mean())
        shaped = centred_ranks(fit)
        grad = ((shaped[: args.pairs] - shaped[args.pairs:]) @ eps) / (2 * args.pairs * args.sigma)
        theta = theta + opt.step(grad)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g, m, ci = (np.array(v) for v in zip(*curve))
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    ax.axhspan(rule_mean - rule_ci, rule_mean + rule_ci, color="0.85")
    ax.axhline(rule_mean, color="0.3", ls="--", label="rule-based swarm (simulate, 95 % CI)")
    ax.plot(np.arange(len(train_curve)), train_curve, color="tab:blue", alpha=0.35, lw=1,
            label="population mean (training seeds)")
    ax.errorbar(g, m, yerr=ci, color="tab:blue", marker="o", capsize=3,
                label="ES policy (held-out seeds, 95 % CI)")
    ax.set_xlabel("generation")
    ax.set_ylabel(f"{args.metric}")
    ax.set_title(f"{args.task}, {args.model} model, {args.action} action, N = {args.N}, "
                 f"{args.steps} iterations", fontsize=9)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"start {args.metric} {m[0]:.2f}, end {m[-1]:.2f}, rule-based {rule_mean:.2f}; "
          f"curve written to {args.out} ({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
