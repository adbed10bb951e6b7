# Wide nonlinear preset: config/nonlinear.yaml's study (both map forms, the configurations of
# comparisons a-d, 14 seeds, the learnable ceiling on seeds 0-4) on the wide box and its body
# (config/wide.yaml). The nonlinear net is the one design pass 4 chose for this box too
# (config.yaml's ann.nonlinear; docs/design.md). Wall-time budget: as nonlinear.yaml's, 3.5
# hours on 2 cores. Its own results root. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/wide.yaml config/nonlinear.yaml config/wide_nonlinear.yaml
results_root: results/wide_nonlinear
