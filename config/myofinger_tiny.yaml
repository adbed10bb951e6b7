# Tiny preset of the MJCF path for tests/test_pipeline.py: MyoSuite's finger through every
# stage in about 35 s on 2 cores (docs/performance.md). Not a study: its numbers mean nothing.
# Run with
#   snakemake --cores 2 --configfile config/config.yaml config/myofinger.yaml config/myofinger_tiny.yaml
results_root: results/myofinger_tiny
babble:
  duration_s: 5.0
task:
  cyclical: {duration_s: 2.0}
  p2p: {duration_s: 2.0}
learn:
  refinements: 1
seeds: [0, 1]
curricula:
  tiny: [air, light]
study:
  curricula: [tiny]
  tasks: [cyclical]
render:
  videos: {curriculum: tiny, seed: 0, best: fb1-tac0-single, worst: fb0-tac0-single}
audit:
  n_postures: 20
  hold_s: 0.2
  grid: 4
