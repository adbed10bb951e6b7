# Tiny preset for tests/test_pipeline.py (kill and resume, corrupted inputs): every stage of
# the pipeline in about 15 s on 2 cores (docs/performance.md). Not a study: its numbers mean
# nothing. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/tiny.yaml
results_root: results/tiny                      # its own folder, beside the default study
babble:
  duration_s: 5.0
task:
  cyclical: {duration_s: 2.0}
  p2p: {duration_s: 2.0}
learn:
  refinements: 1
seeds: [0, 1]
curricula:
  tiny: [air, floor]                                  # two stages: a warm start is exercised
study:
  curricula: [tiny]
  tasks: [cyclical]
  configurations:                                     # the two sides of the feedback comparison
    - {feedback: false, tactile: false, ann: multi}
    - {feedback: true,  tactile: false, ann: multi}
audit:                                                # the body audit, cut to a token size
  n_postures: 20
  hold_s: 0.2
  grid: 4
render:                                               # the videos of the tiny study's two sides
  videos: {curriculum: tiny, seed: 0, best: fb1-tac0-multi, worst: fb0-tac0-multi}
