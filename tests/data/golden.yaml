# Golden campaign: every built-in task x model, stored by the code of issue 23 (the one allowed
# change of results: the motion update's new formulation and noise sampler, docs/model.md
# section 4.4), replacing the campaign stored by commit 52390b6. tests/test_golden.py re-runs
# every stored trial and requires the very same numbers, bit for bit: no later change may
# change a result. Made with: swarmcomm campaign run tests/data/golden.yaml --db golden.sqlite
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
