# The part of the wide preset reported for 2026-12-14 (the whole preset did not fit that
# session): seeds 0-4, on top of config/comparisons.yaml's six configurations. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/wide.yaml config/comparisons.yaml config/wide_subset.yaml
seeds: [0, 1, 2, 3, 4]
