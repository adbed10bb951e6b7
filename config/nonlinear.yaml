# Nonlinear preset (docs/results.md, Past the affine ceiling): the configurations of the
# paper's comparisons (a)-(d) with the paper's linear map and with a nonlinear one (tanh),
# 14 seeds, on the paper's box; the map's form is a factor of the ANOVA, and the runs of
# seeds 0-4 get the learnable-ceiling reference beside the least-squares one (limits.md).
# The nonlinear net's settings (config.yaml's ann.nonlinear: tanh, 32 / 8 hidden units) were
# chosen on design seeds 100-102 before any of these runs (docs/design.md, pass 4); the best
# configuration, named in advance, is fb1-tac1-multi-tanh. Wall-time budget: 3.5 hours on 2
# cores (672 runs, half of them nonlinear, and 240 ceiling nets; docs/performance.md has the
# measured time beside its floor). Its own results root. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/nonlinear.yaml
results_root: results/nonlinear
study:
  configurations:
    - {feedback: true,  tactile: false, ann: multi}   # a, b, c
    - {feedback: false, tactile: false, ann: multi}   # a, c
    - {feedback: true,  tactile: false, ann: single}  # b
    - {feedback: false, tactile: true,  ann: multi}   # c
    - {feedback: true,  tactile: true,  ann: multi}   # d: best
    - {feedback: false, tactile: false, ann: single}  # d: worst
    - {feedback: true,  tactile: false, ann: multi,  activation: tanh}
    - {feedback: false, tactile: false, ann: multi,  activation: tanh}
    - {feedback: true,  tactile: false, ann: single, activation: tanh}
    - {feedback: false, tactile: true,  ann: multi,  activation: tanh}
    - {feedback: true,  tactile: true,  ann: multi,  activation: tanh}
    - {feedback: false, tactile: false, ann: single, activation: tanh}
ceiling:
  seeds: [0, 1, 2, 3, 4]
