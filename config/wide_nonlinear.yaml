# Wide nonlinear preset: config/nonlinear.yaml's study on the wide box and its body
# (config/wide.yaml). Its own results root. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/wide.yaml config/nonlinear.yaml config/wide_nonlinear.yaml
results_root: results/wide_nonlinear
