# G2P on a body it was never designed for: MyoSuite's tendon-driven index finger
# (myo-sim 0.2.3, Apache 2.0: models/legacy/finger/myofinger_v0.xml in the installed package,
# MyoSuite's legacy path, read from there, never copied), 4 hinge joints and 5 muscles, a fixed
# base and no touch sensors. docs/your_body.md: how this file was made, and how to bring a body.
#   snakemake --cores 2 --configfile config/config.yaml config/myofinger.yaml
# The quadruped's parametric `body:` keys stay in the merged config and are not used.
results_root: results/myofinger
body:
  mjcf:
    model: "myo_sim:models/legacy/finger/myofinger_v0.xml"
    name: finger                      # one limb: every joint and muscle of the model
    joints: [IFadb, IFmcp, IFpip, IFdip]
    muscles: null                     # every actuator: extn, adabR, adabL, mflx, dflx
    limbs: null
    load: {body: distal, pos: [0.27, 0.0, 0.3], radius: 0.01}   # at the fingertip site IFtip
cases:                                # the model's own fixed base; a load at the fingertip
  air:   {fixed: true, floor: false, load_density: null}
  light: {fixed: true, floor: false, load_density: null, load_kg: 0.05}   # 15 % of the finger
  heavy: {fixed: true, floor: false, load_density: null, load_kg: 0.10}   # 30 %
curricula:
  E2H: [air, light, heavy]
  H2E: [heavy, light, air]
learn:
  scaling_case: air
# Task boxes: the central 90 % of the angles babbled on design seeds 100-102, 0.05 rad inside
# the joint ranges (`g2p boxes config/config.yaml config/myofinger.yaml`, docs/your_body.md),
# fixed before any study run and not changed after.
task:
  cyclical:
    joints:
      IFadb: {range: [-0.35, 0.35], phase_rad: 0.0}
      IFmcp: {range: [0.05, 0.95], phase_rad: 0.0}
      IFpip: {range: [0.05, 0.95], phase_rad: 1.5707963267948966}
      IFdip: {range: [0.05, 0.95], phase_rad: 1.5707963267948966}
  p2p:
    joints:
      IFadb: {range: [-0.35, 0.35]}
      IFmcp: {range: [0.05, 0.95]}
      IFpip: {range: [0.05, 0.95]}
      IFdip: {range: [0.05, 0.95]}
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
