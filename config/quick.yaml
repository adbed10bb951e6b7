# Quick preset: every stage and every configuration the paper's four comparisons (and the
# hybrid comparison) need, on a reduced grid. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/quick.yaml
results_root: results/quick                      # its own folder, beside the default study
babble:
  duration_s: 20.0
learn:
  refinements: 2
seeds: [0, 1, 2]
study:
  curricula: [E2H]
  tasks: [cyclical]
  configurations:
    - {feedback: false, tactile: false, ann: single}   # worst
    - {feedback: false, tactile: false, ann: multi}
    - {feedback: true,  tactile: false, ann: single}
    - {feedback: true,  tactile: false, ann: multi}
    - {feedback: false, tactile: true,  ann: multi}
    - {feedback: true,  tactile: true,  ann: multi}    # best
    - {feedback: true,  tactile: true,  ann: hybrid}
