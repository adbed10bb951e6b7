# G2P on a body it was never designed for: MyoSuite's arm with 2 joints (shoulder elevation,
# elbow flexion) and 6 muscles (myo-sim 0.2.3, Apache 2.0:
# models/legacy/elbow/myoelbow_2dof6muscles.xml in the installed package, MyoSuite's legacy
# path, read from there, never copied), a fixed base and no touch sensors. The triceps' and
# biceps' long heads span both joints: one limb. docs/your_body.md: how this file was made.
#   snakemake --cores 2 --configfile config/config.yaml config/myoelbow.yaml
# The quadruped's parametric `body:` keys stay in the merged config and are not used.
results_root: results/myoelbow
body:
  mjcf:
    model: "myo_sim:models/legacy/elbow/myoelbow_2dof6muscles.xml"
    name: arm                         # one limb: every joint and muscle of the model
    joints: [r_shoulder_elev, r_elbow_flex]
    muscles: null                     # every actuator: TRIlong TRIlat TRImed BIClong BICshort BRA
    limbs: null
    load: {body: r_ulna_radius_hand, pos: [0.007, -0.261, 0.065], radius: 0.03}  # at the wrist
cases:                                # the model's own fixed base; a load at the wrist
  air:   {fixed: true, floor: false, load_density: null}
  light: {fixed: true, floor: false, load_density: null, load_kg: 0.5}   # 15 % of the arm
  heavy: {fixed: true, floor: false, load_density: null, load_kg: 1.0}   # 30 %
curricula:
  E2H: [air, light, heavy]
  H2E: [heavy, light, air]
learn:
  scaling_case: air
# Task boxes: the central 90 % of the angles babbled on design seeds 100-102, 0.05 rad inside
# the joint ranges (`g2p boxes config/config.yaml config/myoelbow.yaml`, docs/your_body.md),
# fixed before any study run and not changed after.
task:
  cyclical:
    joints:
      r_shoulder_elev: {range: [-0.90, -0.10], phase_rad: 0.0}
      r_elbow_flex: {range: [0.05, 2.20], phase_rad: 1.5707963267948966}
  p2p:
    joints:
      r_shoulder_elev: {range: [-0.90, -0.10]}
      r_elbow_flex: {range: [0.05, 2.20]}
# Every configuration the body can have: one limb (multi and hybrid are single's twin, left
# out), no touch sensors (tactile left out). Claims (b)-(d) need them: untested on this body.
study:
  curricula: [E2H, H2E]
  tasks: [cyclical, p2p]
  configurations:
    - {feedback: false, tactile: false, ann: single}
    - {feedback: true,  tactile: false, ann: single}
paper:                                # the authors ran the quadruped only
  authors_median_deg: null
  authors_worst_median_deg: null
render:
  videos: {curriculum: E2H, seed: 0, best: fb1-tac0-single, worst: fb0-tac0-single}
