# The best configuration in both map forms only (fb1-tac1-multi and its tanh twin), on top of
# a nonlinear or injury preset: the runs are the preset's own (same results root, same jobs),
# so the full preset later reuses them; its tables, ANOVA (the map's form) and limits page
# cover these two configurations until the full preset has run. Run with, for example,
#   snakemake --cores 2 --configfile config/config.yaml config/nonlinear.yaml config/best_only.yaml
study:
  configurations:
    - {feedback: true, tactile: true, ann: multi}
    - {feedback: true, tactile: true, ann: multi, activation: tanh}
