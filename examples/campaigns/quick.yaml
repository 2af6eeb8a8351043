# A quick campaign: every task of the study with every communication model (metric, visual,
# topological at n_top 7), small swarms and short trials. Runs in well under a minute on two
# cores:
#
#   swarmcomm campaign plan examples/campaigns/quick.yaml
#   swarmcomm campaign run  examples/campaigns/quick.yaml --db quick.sqlite
#   swarmcomm campaign status --db quick.sqlite
#   swarmcomm analyze quick.sqlite --out quick-report
#
# See paper.yaml for every key of a campaign file.
name: quick
seed: 1
trials: 2                      # replicates per cell (--trials K overrides)

common:
  fixed:
    N: 40                      # a small swarm for every task
  factors:
    r_r: [10, 20]              # repulsion radius, px
    r_o: {times: r_r, levels: [2.0]}   # r_o = 2 r_r  (stored as r_o and r_o_ratio)
    r_a: {times: r_o, levels: [2.0]}   # r_a = 2 r_o

tasks:
  targets:
    steps: 400
    factors: {N_o: [3], N_t: [10, 20]}
  goal:
    steps: 500
    factors: {N_o: [3, 6]}
  rally:
    steps: 400
    factors: {p_i: [0.16, 0.24], g: [1, 2]}
  disperse:
    steps: 150
    factors: {N_o: [3], s: [0.45, 1.35]}
  avoid:
    steps: 150
  follow:
    steps: 500

models:
  - metric
  - visual
  - topological: {n_top: 7}
