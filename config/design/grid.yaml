# Design pass (issue 9): the reduced grid every body candidate is run on. Design seeds lie
# outside the reported ones (0-13), so the chosen body cannot be fitted to the reported runs.
# Run a candidate with
#   snakemake --cores 2 --configfile config/config.yaml config/design/grid.yaml config/design/candidates/<candidate>.yaml
seeds: [100, 101, 102]
study:
  curricula: [E2H, H2E]
  tasks: [cyclical, p2p]
  configurations:                                     # the sides of comparisons a-d
    - {feedback: true,  tactile: false, ann: multi}   # a, b, c
    - {feedback: false, tactile: false, ann: multi}   # a, c
    - {feedback: true,  tactile: false, ann: single}  # b
    - {feedback: false, tactile: true,  ann: multi}   # c
    - {feedback: true,  tactile: true,  ann: multi}   # d: best
    - {feedback: false, tactile: false, ann: single}  # d: worst
