# Tiny injury preset for tests/test_pipeline.py: the injury study's every stage in a few
# minutes, one configuration with both map forms (linear and tanh, the nonlinear net small).
# Not a study: its numbers mean nothing. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/injury.yaml config/injury_tiny.yaml
results_root: results/injury_tiny
babble:
  duration_s: 5.0
task:
  cyclical: {duration_s: 2.0}
  p2p: {duration_s: 2.0}
ann:
  nonlinear: {hidden_single: 8, hidden_multi: 4, batch_size: 1024, epochs_babble: 5, epochs_refine: 2}
learn:
  refinements: 1
injury:
  refinements: 3             # the post-onset stages' own budget, longer than the others'
seeds: [0, 1]                # two: the paired tests need a pair
study:
  tasks: [cyclical]
  configurations:
    - {feedback: true, tactile: false, ann: multi}
    - {feedback: true, tactile: false, ann: multi, activation: tanh}
ceiling:                     # the learnable ceiling's jobs and limits page, on seed 0
  seeds: [0]
  hidden_units: 16
  max_epochs: 10
audit:
  n_postures: 20
  hold_s: 0.2
  grid: 4
