# Wide preset: the harder task box of the authors' earlier code (thigh -0.8..0.6, shin
# -1.0..0.8 rad: 2.8x and 4x the final box), same body, same protocol (6 refinements), under
# its own results root so it lives beside the default study. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/wide.yaml
results_root: results/wide
task:
  cyclical:
    thigh_range: [-0.8, 0.6]
    shin_range: [-1.0, 0.8]
  p2p:
    thigh_range: [-0.8, 0.6]
    shin_range: [-1.0, 0.8]
paper:
  authors_median_deg: null                            # the authors reported the final box only
