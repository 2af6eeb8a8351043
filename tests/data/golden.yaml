# Golden campaign: every built-in task x model, stored by the code before the speed work
# (commit 52390b6). tests/test_golden.py re-runs every stored trial and requires the very same
# numbers, bit for bit: the fast paths must not change a result.
name: golden
seed: 20261216
trials: 1
common:
  fixed: {steps: 120}
  factors:
    N: [25, 130]
    swarming: [additive, priority]
    p_drop: [0.0, 0.1]
tasks: [targets, goal, rally, disperse, avoid, follow, flock]
models: [metric, visual, {topological: {n_top: [5]}}]
