# The full study (docs/methods.md). Every number of the study lives here, not in code.
# Override numbers with an extra `--configfile my.yaml` (later files win); `--config key=value`
# passes values inside lists and mappings as strings, which the schema rejects (config/README.md).

# Every output of this config (datasets, checkpoints, tables, figures, logs) lives under this
# folder, so presets with their own root (config/wide.yaml: results/wide) never overwrite it.
results_root: results

body:
  timestep: 0.0025          # s (paper)
  gravity: 9.81             # m/s^2
  integrator: implicitfast
  density: 1000             # kg/m^3, every part (paper)
  visual_density: 10        # head, neck, tail (paper)
  torso:
    half_size: [0.5, 0.25, 0.005]  # m; design pass: published 1.0 x 0.5 footprint, 1 cm thick
    height: 0.7                     # m, torso centre in the air case
    start_clearance: 0.005          # m, feet above the floor at the start of a floor trial
    start_height: null              # m, torso centre at the start of a floor trial; null:
                                    # from start_clearance (the lowest foot that far up)
  hip: {x: 0.5, y: 0.25}            # m, hips at x = +-0.5, y = +-0.25 (published)
  load:
    half_size: [0.2, 0.2, 0.0067]   # m; design pass: published footprint, light = 20 % of the body
    pos: null                       # m, centre in the torso frame; null: centred on its top
  root: {armature: 0.0, damping: 0.0}   # the free root joints (floor cases): no friction
  visual:                           # head, neck, tail at visual_density; x outward of the torso's
    neck: {end: front, x: 0.0, z: 0.075, pitch: 0.87, size: [0.046, 0.075]}       # capsule
    head: {end: front, x: 0.1, z: 0.18, pitch: 1.7, size: [0.08, 0.095, 0.2]}     # ellipsoid
    tail: {end: back, x: 0.03, z: 0.075, pitch: -0.87, size: [0.026, 0.035]}      # capsule
  contact:
    condim: 3
    friction: [1.0, 0.1, 0.1]
    solimp: [0.0, 0.8, 0.01]
    solref: [0.02, 1.0]
    collide_visual: false           # head, neck and tail touch nothing (true: the floor too)
    collide_wrap: false             # nor do the hip and knee cylinders
  leg:
    thigh_range: [-1.0, 0.7]        # rad (published)
    shin_range: [-1.2, 0.87]        # rad (published)
    thigh_damping: 6.0              # N m s/rad; design pass 2 (docs/design.md; authors' final 10)
    shin_damping: 4.0               # design pass 2 (authors' final 8)
    thigh_stiffness: 240.0          # N m/rad; design pass 2: passive joint spring that keeps the
    shin_stiffness: 240.0           # muscles' random postures inside the task box
    thigh_springref: -0.55          # rad; design pass 2: spring rest at the task box's centre
    shin_springref: 0.225           # rad
    armature: 0.01                  # kg m^2; design pass (published 0.1)
    solimplimit: [0.0, 0.8, 0.03]
    solreflimit: [0.02, 1.0]
    tendon_stiffness: 50.0          # N/m (published default)
    limb_radius: 0.02               # m, thigh and shin capsules (design pass; published 0.046)
    wrap_radius: 0.075              # m, the hip and knee cylinders tendons wrap around
    wrap_half_length: 0.01          # design pass (published 0.05); the radius sets the moment arm
    knee: [-0.14, -0.24]            # (x, z) of the knee in the thigh frame
    foot: [0.125, -0.1775]          # (x, z) of the foot tip in the shin frame
    touch_size: [0.05, 0.01]        # touch site capsule (radius, half-length) at the foot
    # tendon routing (published): sites on torso (relative to the hip), thigh and shin
    torso_sites: [[0.15, 0.25], [-0.15, 0.15], [0.15, 0.15]]
    thigh_sidesites: [[-0.1050, 0.1179], [0.1550, -0.0311]]
    thigh_sites: [[0.0012, -0.0986], [-0.1320, -0.0708], [-0.0661, -0.1154]]
    shin_sidesites: [[-0.1238, -0.0847], [0.1238, 0.0847]]
    shin_sites: [[0.0067, -0.0984], [0.0893, -0.0419]]
    tendon_paths:
      - [S0, "HIP:0", S5, "KNEE:3", S7]
      - [S1, "HIP:1", S3]
      - [S2, "HIP:0", S4, "KNEE:2", S6]
    # Limb capsules and the touch site placed by their own pose, {pos: [x, z], pitch: rad about
    # y, half_length: m} (the touch site without half_length: touch_size has it); null: the
    # thigh's capsule runs from the hip to the knee, the shin's from the knee to the foot, and
    # the touch site sits at the foot along that line
    thigh_limb: null
    shin_limb: null
    touch_site: null
  muscle:
    force: 120.0                    # N peak active force (paper)
    gear: 10.0                      # design pass: 1.2 kN at the tendon (published gear=100)
    operating_range: [0.75, 1.05]   # MuJoCo muscle default
    timeconst: [0.01, 0.04]         # s, activation / deactivation
    vmax: 10.0                      # design pass: shortening velocity limit, L0/s (MuJoCo 1.5)
    lengthrange_grid: 21            # grid points per joint for the tendon-length sweep
    lengthrange: sweep              # muscle length ranges from that sweep; compiler: MuJoCo's
                                    # own computation when it compiles the model

cases:
  air:   {fixed: true,  floor: false, load_density: null}
  floor: {fixed: false, floor: true,  load_density: null}
  light: {fixed: false, floor: true,  load_density: 1000}
  heavy: {fixed: false, floor: true,  load_density: 2000}
  # Injured bodies (run by config/injury.yaml, not by the default study): the floor
  # case with the right-back hip muscle (act_rb_1) at 30 % of its force, or cut (0: no force
  # and no tendon stiffness left, the tendon carries nothing).
  weak:  {fixed: false, floor: true,  load_density: null, injury: {leg: rb, muscle: 1, fraction: 0.3}}
  cut:   {fixed: false, floor: true,  load_density: null, injury: {leg: rb, muscle: 1, fraction: 0.0}}

# Tasks (docs/methods.md, Tasks): the authors' final task box (their results
# cur4_xmlVer11_TD_V4, from which the paper's figures and its 4-degree headline come), both
# tasks. It lies inside the body's joint ranges: the joint stops do not do the tracking.
# The wider box of their earlier code is the preset config/wide.yaml.
task:
  cyclical:
    duration_s: 10.0
    frequency_hz: 1.5
    phase_rad: 1.5707963267948966   # shin lags thigh by pi/2
    thigh_range: [-0.8, -0.3]       # rad (authors' final box)
    shin_range: [0.0, 0.45]         # rad
  p2p:
    duration_s: 10.0
    n_targets: 10                   # each held duration_s / n_targets
    thigh_range: [-0.8, -0.3]
    shin_range: [0.0, 0.45]
    smoothing_s: 0.05               # moving-average window before differentiating
    smoothing: moving_average       # centred (filtfilt: forward and backward, the authors')
    refilter_second_pair: false     # true: RF and LB take the RB/LF targets smoothed again
    thigh_targets: per_case         # per_run: one draw for every case and the backward test

# Motor babbling (docs/methods.md, Motor babbling)
babble:
  duration_s: 60.0
  switch_rate_hz: 3.0               # design pass (published 1): redraw probability rate*dt per step
  low: 0.0
  high: 1.0

# The inverse map (docs/methods.md, The inverse map)
ann:
  hidden_single: 24
  hidden_multi: 6
  activation: linear                # hidden units: linear (the paper's: an affine map), tanh,
                                    # logistic (docs/methods.md, the inverse map)
  lr: 0.01
  val_fraction: 0.2
  patience: 5
  batch_size: 4096                  # not stated by the paper; large batches train fast
  batch_block: 64                   # rows kept together in each call's minibatches (docs/methods.md,
                                    # Decisions); 1: every row reshuffled every epoch
  epochs_babble: 25
  epochs_refine: 5
  single_row_stride: 1              # the single net's rows: every n-th of its split
  keep_start: true                  # a training call never leaves the map worse on its split
  reset_optimizer: false            # Adam's moments carry over from call to call
  nonlinear:                        # a tanh or logistic net (a configuration's `activation`)
    hidden_single: 32               # trains with these in place of the numbers above; chosen
    hidden_multi: 8                 # on design seeds 100-102 (docs/design.md, pass 4)
    batch_size: 4096
    epochs_babble: 25
    epochs_refine: 5

feedback:
  kp: 4.0
  ki: 5.0
  kd: 0.05

learn:
  refinements: 6                    # per case (the authors' final runs)
  scaling_case: floor               # input spread measured on a babbling in this case
  error_window: 0.5                 # RMSE over the last half of each trial
  scaling_babbling: per_run         # per curriculum and seed (shared: one, from scaling_seed)
  scaling_seed: 0
  touch_scale: per_sensor           # each foot by its own spread (mean: one spread for four)
  targets: applied                  # train on the activations MuJoCo applied (raw: net output)
  keep_every_attempt: false         # per-step records: false keeps each case's first attempt
                                    # after babbling and its last (every attempt's errors stay
                                    # in the tables); true keeps every attempt's (docs/performance.md: disk)
  # data:                            # the data policy (docs/methods.md, Data policies):
  #   policy: keep_all                # of a configuration naming none; keep_all (absent, the
  #                                   # paper's): every row so far; window: the newest rows;
  #                                   # decay: every row, weighted by its age
  #   window_rows: 20000              # window: the rows each retraining reads
  #   half_life_rows: 20000.0         # decay: rows after which a row's weight is halved

# Seeds of the derived random streams (babbling per case, scaling babbling, nets, p2p targets)
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]

# How the runs are packed into jobs. No result depends on it; changing it reruns the
# babbling, learning and backward jobs (their seeds change), with the same data.
jobs:
  seeds_per_job: 7                  # the seeds one babbling / learning / backward job runs in
                                    # turn, in one process (seed s in chunk s // 7): start-up
                                    # paid once per chunk; 1 on a cluster for the most parallel
                                    # jobs (config/README.md)

# Each stage babbles on its case, then attempts; an entry {case: weak, babble: false} is an
# unannounced body change: attempts and refinements only, with the map carried over.
curricula:
  E2H: [air, floor, light, heavy]
  H2E: [heavy, light, floor, air]

# What the study runs: every curriculum x task x configuration x seed (an entry's optional
# `activation` and `data` pick its map's form and data policy: ann.activation, learn.data)
study:
  curricula: [E2H, H2E]
  tasks: [cyclical, p2p]
  configurations:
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

# The learnable-ceiling reference (docs/methods.md, The references): for the runs of `seeds`,
# a nonlinear net of `hidden_units` (a per-leg structure: split evenly over its legs' nets)
# trained on the run's final rows until its validation loss stops falling (ann.patience), at
# most `max_epochs`, then run through the same backward test as the map. None in the default
# study; the nonlinear presets (config/nonlinear.yaml) run it on seeds 0-4.
ceiling:
  seeds: []
  activation: tanh
  hidden_units: 128
  max_epochs: 500
  batch_size: 1024

# The body audit (docs/quadruped_body.md)
audit:
  n_postures: 300
  hold_s: 1.5
  grid: 8
  limit_margin: 0.05
  seed: 0

# What the paper's authors reported on this task box (docs/results.md): the median backward
# error (degrees, 64 runs, E2H) of the best configuration, which the summary sets beside ours.
# null in a preset whose task the authors did not report (config/wide.yaml).
paper:
  authors_median_deg:               # best: feedback, touch, one net per leg
    cyclical: {air: 3.00, floor: 3.47, light: 3.58, heavy: 3.68}
    p2p: {air: 4.70, floor: 4.92, light: 5.11, heavy: 5.04}
  authors_worst_median_deg:         # worst: no feedback, no touch, one net
    cyclical: {air: 5.26, floor: 5.63, light: 6.94, heavy: 8.31}
    p2p: {air: 8.78, floor: 9.34, light: 8.99, heavy: 9.75}
  replication:                      # results/replication.md: ours beside theirs, per cell
    tolerance: 0.15                 # "within" when our median is within 15 % of theirs
    resamples: 10000                # percentile bootstrap of the median over seeds, 95 %
    seed: 0

# Videos of trials (docs/results.md, Videos): replayed from the recorded generalized positions, never
# simulated again. `snakemake --cores 2 videos` renders `videos:`'s selection; any run's trial
# has a wildcard target (docs/results.md, Videos). Nothing here changes the dynamics.
render:
  width: 640                        # px, one picture
  height: 480
  fps: 30                           # frame i is the recorded state nearest i / fps s
  crf: 23                           # H.264 constant rate factor (lower: larger, sharper)
  preset: veryfast                  # x264 speed preset: half medium's encoding time, 1 % larger
  camera:                           # tracks the torso: the same framing in every case
    distance: 2.4                   # m from the look-at point
    azimuth_deg: 125                # 90: a side view from the right (-y); more: from the front
    elevation_deg: -14
    lookat: [0.0, 0.0, -0.2]        # m, relative to the torso centre
  light_height: 2.5                 # m above the torso, following it
  floor:                            # a checker floor, so the body's motion over it shows
    square: 0.25                    # m, side of one checker square
    rgb1: [0.35, 0.38, 0.42]
    rgb2: [0.55, 0.58, 0.62]
  quality:                          # software rendering (llvmpipe): about 6x faster than
    shadows: false                  # MuJoCo's defaults; shadows: true takes 2.4x the render time
    shadowsize: 1024
    offsamples: 0                   # no multisampling
    numslices: 12
    numstacks: 8
  plot_leg: rf                      # the leg whose desired and actual angles the pairs plot
  plot_height: 240                  # px, the plot under each picture of a pair
  filmstrip_every_s: 1.0            # one frame a second in the PNG filmstrip
  filmstrip_width: 320              # px, one frame of the filmstrip
  videos:                           # what `snakemake videos` renders, for every study task
    curriculum: E2H
    seed: 0
    best: fb1-tac1-multi
    worst: fb0-tac0-single
