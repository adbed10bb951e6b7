# Tiny nonlinear preset: the tiny preset with each configuration's map in two forms (linear
# and tanh, a small net) and the learnable ceiling on seed 0: every stage of the map-form study
# (mixed tables, the form's ANOVA, the ceiling's jobs and limits page) in about a minute. Not a
# study: its numbers mean nothing. tests/test_pipeline.py adds its study to the tiny preset's
# finished one. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/tiny.yaml config/nonlinear_tiny.yaml
results_root: results/nonlinear_tiny
ann:
  nonlinear: {hidden_single: 8, hidden_multi: 4, batch_size: 1024, epochs_babble: 5, epochs_refine: 2}
study:
  configurations:
    - {feedback: false, tactile: false, ann: multi}
    - {feedback: true,  tactile: false, ann: multi}
    - {feedback: false, tactile: false, ann: multi, activation: tanh}
    - {feedback: true,  tactile: false, ann: multi, activation: tanh}
ceiling:
  seeds: [0]
  hidden_units: 16
  max_epochs: 10
