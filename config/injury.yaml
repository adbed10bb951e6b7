# The injury study (docs/results.md): lifelong learning through injury. After air and the floor, the
# right-back hip muscle (act_rb_1) weakens to 30 % of its force (case `weak`), then its tendon
# is cut (`cut`); the control walks the same number of stages on the healthy floor. Both
# curricula, both tasks, the default study's 10 configurations and the best one's twin with
# the nonlinear map (fb1-tac1-multi-tanh), 14 seeds. Run with
#   snakemake --cores 2 --configfile config/config.yaml config/injury.yaml
results_root: results/injury                    # its own folder, beside the default study
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]
curricula:
  injury: [air, floor, weak, cut]
  injury_control: [air, floor, floor, floor]    # the same stages, no injury
study:
  curricula: [injury, injury_control]           # tasks: the default's
  configurations:                               # the default's ten (config.yaml), and one more
    - {feedback: false, tactile: false, ann: single}
    - {feedback: false, tactile: false, ann: multi}
    - {feedback: false, tactile: true,  ann: single}
    - {feedback: false, tactile: true,  ann: multi}
    - {feedback: true,  tactile: false, ann: single}
    - {feedback: true,  tactile: false, ann: multi}
    - {feedback: true,  tactile: true,  ann: single}
    - {feedback: true,  tactile: true,  ann: multi}
    - {feedback: false, tactile: true,  ann: hybrid}
    - {feedback: true,  tactile: true,  ann: hybrid}
    # the best configuration with the nonlinear map: its settings are config.yaml's
    # ann.nonlinear, chosen in docs/design.md (pass 4)
    - {feedback: true,  tactile: true,  ann: multi, activation: tanh}
injury:
  curriculum: injury
  control: injury_control
  tolerance: 0.1     # recovered: an attempt within 10 % of the seed's last floor attempt
  margin: 0.1        # equivalence (TOST) and non-inferiority margin: a ratio of 1.1
  alpha: 0.05
  refinements: 30    # weak and cut, and the control's floor stages 2-3 (learn.refinements: 6);
                     # the first attempts of stage 2 are bit for bit those of 6 refinements
