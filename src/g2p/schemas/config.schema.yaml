$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the G2P quadruped study (see config/config.yaml for meanings).
$defs:
  pos: {type: number, exclusiveMinimum: 0}
  nonneg: {type: number, minimum: 0}
  posint: {type: integer, minimum: 1}
  nonnegint: {type: integer, minimum: 0}
  pair: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
  triple: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
  triple_pos: {type: array, items: {$ref: "#/$defs/pos"}, minItems: 3, maxItems: 3}
  range: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
  # H.264 (yuv420p) needs even frame sizes
  even_px: {type: integer, minimum: 16, maximum: 4096, multipleOf: 2}
  rgb: {type: array, items: {type: number, minimum: 0, maximum: 1}, minItems: 3, maxItems: 3}
  configuration_name:
    type: string
    pattern: "^fb[01]-tac[01]-(single|multi|hybrid)(-(tanh|logistic))?$"
  # Case names are defined by the config's own `cases:` (g2p.config checks every reference).
  case_name: {type: string, pattern: "^[A-Za-z0-9_]+$"}
  curriculum_stage:
    description: a stage of a curriculum, a case's name (it babbles on the case, then
      attempts), or {case, babble}; babble false is an unannounced body change, attempted and
      refined with the map carried over, no babbling (not the first stage)
    if: {type: object}
    then:
      type: object
      additionalProperties: false
      required: [case, babble]
      properties:
        case: {$ref: "#/$defs/case_name"}
        babble: {type: boolean}
    else: {$ref: "#/$defs/case_name"}
  visual_part:
    type: object
    additionalProperties: false
    required: [end, x, z, pitch, size]
    properties:
      end: {enum: [front, back]}
      x: {type: number}
      z: {type: number}
      pitch: {type: number}
      size: {type: array, items: {$ref: "#/$defs/pos"}, minItems: 2, maxItems: 3}
  authors_deg:
    oneOf:
      - {type: "null"}
      - type: object
        additionalProperties: false
        properties:
          cyclical: {$ref: "#/$defs/per_case_deg"}
          p2p: {$ref: "#/$defs/per_case_deg"}
  per_case_deg:
    type: object
    additionalProperties: false
    patternProperties: {"^[A-Za-z0-9_]+$": {$ref: "#/$defs/pos"}}
  # A limb capsule by centre (x, z in its segment's frame), pitch about y (rad) and half-length
  limb_pose:
    oneOf:
      - {type: "null"}
      - type: object
        additionalProperties: false
        required: [pos, pitch, half_length]
        properties:
          pos: {$ref: "#/$defs/pair"}
          pitch: {type: number}
          half_length: {$ref: "#/$defs/pos"}
  task_joint_ranges:
    thigh_range: {$ref: "#/$defs/range"}
    shin_range: {$ref: "#/$defs/range"}
  name: {type: string, minLength: 1}
  names: {type: array, items: {$ref: "#/$defs/name"}, minItems: 1, uniqueItems: true}
  names_or_null:
    type: [array, "null"]
    items: {$ref: "#/$defs/name"}
    minItems: 1
    uniqueItems: true
  # An MJCF body's task boxes, joint by joint (null: none; the quadruped's are thigh/shin_range)
  task_joints:
    type: [object, "null"]
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [range]
      properties:
        range: {$ref: "#/$defs/range"}
  task_joints_phased:
    type: [object, "null"]
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [range]
      properties:
        range: {$ref: "#/$defs/range"}
        phase_rad: {type: number}
  # One leg's own numbers in a case (cases.<case>.body.legs.<leg>)
  leg_change:
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      thigh_damping: {$ref: "#/$defs/nonneg"}
      shin_damping: {$ref: "#/$defs/nonneg"}
      thigh_stiffness: {$ref: "#/$defs/nonneg"}
      shin_stiffness: {$ref: "#/$defs/nonneg"}
      thigh_springref: {type: number}
      shin_springref: {type: number}
      armature: {$ref: "#/$defs/nonneg"}
      tendon_stiffness: {$ref: "#/$defs/nonneg"}
      thigh_density: {$ref: "#/$defs/pos"}
      shin_density: {$ref: "#/$defs/pos"}
  # The body's sections, without their required keys: a case's `body` changes some of them
  # (body requires them all).
  body_torso:
    type: object
    additionalProperties: false
    properties:
      half_size: {$ref: "#/$defs/triple_pos"}
      height: {$ref: "#/$defs/pos"}
      start_clearance: {$ref: "#/$defs/nonneg"}
      start_height: {oneOf: [{type: "null"}, {$ref: "#/$defs/pos"}]}
  body_hip:
    type: object
    additionalProperties: false
    properties: {x: {$ref: "#/$defs/pos"}, y: {$ref: "#/$defs/pos"}}
  body_load:
    type: object
    additionalProperties: false
    properties:
      half_size: {$ref: "#/$defs/triple_pos"}
      pos: {oneOf: [{type: "null"}, {$ref: "#/$defs/triple"}]}
  body_root:
    type: object
    additionalProperties: false
    properties: {armature: {$ref: "#/$defs/nonneg"}, damping: {$ref: "#/$defs/nonneg"}}
  body_visual:
    type: object
    additionalProperties: false
    properties:
      neck: {$ref: "#/$defs/visual_part"}
      head: {$ref: "#/$defs/visual_part"}
      tail: {$ref: "#/$defs/visual_part"}
  body_contact:
    type: object
    additionalProperties: false
    properties:
      condim: {enum: [1, 3, 4, 6]}
      friction: {$ref: "#/$defs/triple"}
      solimp: {$ref: "#/$defs/triple"}
      solref: {$ref: "#/$defs/pair"}
      collide_visual: {type: boolean}
      collide_wrap: {type: boolean}
  body_leg:
    type: object
    additionalProperties: false
    properties:
      thigh_range: {$ref: "#/$defs/range"}
      shin_range: {$ref: "#/$defs/range"}
      thigh_damping: {$ref: "#/$defs/nonneg"}
      shin_damping: {$ref: "#/$defs/nonneg"}
      thigh_stiffness: {$ref: "#/$defs/nonneg"}
      shin_stiffness: {$ref: "#/$defs/nonneg"}
      thigh_springref: {type: number}
      shin_springref: {type: number}
      armature: {$ref: "#/$defs/nonneg"}
      solimplimit: {$ref: "#/$defs/triple"}
      solreflimit: {$ref: "#/$defs/pair"}
      tendon_stiffness: {$ref: "#/$defs/nonneg"}
      limb_radius: {$ref: "#/$defs/pos"}
      wrap_radius: {$ref: "#/$defs/pos"}
      wrap_half_length: {$ref: "#/$defs/pos"}
      knee: {$ref: "#/$defs/pair"}
      foot: {$ref: "#/$defs/pair"}
      touch_size: {type: array, items: {$ref: "#/$defs/pos"}, minItems: 2, maxItems: 2}
      torso_sites: {type: array, items: {$ref: "#/$defs/pair"}, minItems: 3, maxItems: 3}
      thigh_sidesites: {type: array, items: {$ref: "#/$defs/pair"}, minItems: 2, maxItems: 2}
      thigh_sites: {type: array, items: {$ref: "#/$defs/pair"}, minItems: 3, maxItems: 3}
      shin_sidesites: {type: array, items: {$ref: "#/$defs/pair"}, minItems: 2, maxItems: 2}
      shin_sites: {type: array, items: {$ref: "#/$defs/pair"}, minItems: 2, maxItems: 2}
      tendon_paths:
        type: array
        minItems: 3
        maxItems: 3
        items:
          type: array
          minItems: 2
          items: {type: string, pattern: "^(S[0-7]|(HIP|KNEE):[0-3])$"}
      thigh_limb: {$ref: "#/$defs/limb_pose"}
      shin_limb: {$ref: "#/$defs/limb_pose"}
      touch_site:
        oneOf:
          - {type: "null"}
          - type: object
            additionalProperties: false
            required: [pos, pitch]
            properties:
              pos: {$ref: "#/$defs/pair"}
              pitch: {type: number}
  body_muscle:
    type: object
    additionalProperties: false
    properties:
      force: {$ref: "#/$defs/pos"}
      gear: {$ref: "#/$defs/pos"}
      operating_range: {$ref: "#/$defs/range"}
      timeconst: {type: array, items: {$ref: "#/$defs/pos"}, minItems: 2, maxItems: 2}
      vmax: {$ref: "#/$defs/pos"}
      lengthrange_grid: {type: integer, minimum: 2}
      lengthrange: {enum: [sweep, compiler]}
type: object
additionalProperties: false
required: [results_root, body, cases, task, babble, ann, feedback, learn, seeds, jobs, curricula,
           study, audit, paper, render]
properties:
  results_root:
    description: folder of every output of this config (relative to the workflow directory)
    type: string
    pattern: "^[A-Za-z0-9_./-]*[A-Za-z0-9_-]$"
  body:
    type: object
    additionalProperties: false
    required: [timestep, gravity, integrator, density, visual_density, torso, hip, load, root,
               visual, contact, leg, muscle]
    properties:
      timestep: {$ref: "#/$defs/pos"}
      gravity: {$ref: "#/$defs/nonneg"}
      integrator: {enum: [Euler, implicit, implicitfast, RK4]}
      density: {$ref: "#/$defs/pos"}
      visual_density: {$ref: "#/$defs/pos"}
      torso:
        $ref: "#/$defs/body_torso"
        required: [half_size, height, start_clearance, start_height]
      hip: {$ref: "#/$defs/body_hip", required: [x, y]}
      load: {$ref: "#/$defs/body_load", required: [half_size, pos]}
      root: {$ref: "#/$defs/body_root", required: [armature, damping]}
      visual: {$ref: "#/$defs/body_visual", required: [neck, head, tail]}
      contact:
        $ref: "#/$defs/body_contact"
        required: [condim, friction, solimp, solref, collide_visual, collide_wrap]
      leg:
        $ref: "#/$defs/body_leg"
        required: [thigh_range, shin_range, thigh_damping, shin_damping, thigh_stiffness,
                   shin_stiffness, thigh_springref, shin_springref, armature, solimplimit,
                   solreflimit, tendon_stiffness, limb_radius, wrap_radius, wrap_half_length,
                   knee, foot, touch_size, torso_sites, thigh_sidesites, thigh_sites,
                   shin_sidesites, shin_sites, tendon_paths, thigh_limb, shin_limb, touch_site]
      muscle:
        $ref: "#/$defs/body_muscle"
        required: [force, gear, operating_range, timeconst, vmax, lengthrange_grid, lengthrange]
      mjcf:
        description: >-
          a body read from an MJCF file instead of the parametric quadruped (null: the
          quadruped); its own timestep, integrator and gravity are kept (g2p.body.mjcf)
        type: [object, "null"]
        additionalProperties: false
        required: [model, name]
        properties:
          model:
            description: a path, or "<installed package>:<path inside it>"
            type: string
            minLength: 1
          name: {$ref: "#/$defs/name"}
          joints:
            description: controlled joints (null every hinge and slide joint, model order)
            $ref: "#/$defs/names_or_null"
          muscles:
            description: muscle actuators (null every actuator, actuator order)
            $ref: "#/$defs/names_or_null"
          limbs:
            description: null one limb named `name` holding every joint and muscle
            type: [object, "null"]
            minProperties: 1
            additionalProperties: false
            patternProperties:
              "^[A-Za-z0-9_]+$":
                type: object
                additionalProperties: false
                required: [joints, muscles]
                properties:
                  joints: {$ref: "#/$defs/names"}
                  muscles: {$ref: "#/$defs/names"}
                  touch: {type: [string, "null"], minLength: 1}
          load:
            description: where a case's load_kg hangs (a point-like mass, no collisions)
            type: [object, "null"]
            additionalProperties: false
            required: [body]
            properties:
              body: {$ref: "#/$defs/name"}
              pos: {$ref: "#/$defs/triple"}
              radius: {$ref: "#/$defs/pos"}
  cases:
    type: object
    additionalProperties: false
    minProperties: 1
    patternProperties:
      "^[A-Za-z0-9_]+$":
        type: object
        additionalProperties: false
        required: [fixed, floor, load_density]
        properties:
          fixed: {type: boolean}
          floor: {type: boolean}
          load_density: {oneOf: [{type: "null"}, {$ref: "#/$defs/pos"}]}
          load_kg:
            description: an MJCF body's load, kg on body.mjcf.load.body (null none)
            type: [number, "null"]
            exclusiveMinimum: 0
          injury:
            description: >-
              one injured muscle: leg (layout name), muscle (index in the leg, from 0), fraction
              of its healthy force left (0: cut, the tendon carries nothing)
            type: object
            additionalProperties: false
            required: [leg, muscle, fraction]
            properties:
              leg: {enum: [rb, rf, lb, lf]}
              muscle: {type: integer, minimum: 0, maximum: 2}
              fraction: {type: number, minimum: 0, maximum: 1}
          body:
            description: >-
              what the case changes of the body: the body's own keys (deep-merged into body:,
              its world keys timestep, gravity and integrator excepted), one leg's numbers
              (legs.<leg>) and one muscle's (muscles.<leg>_<index in the leg>)
            type: object
            additionalProperties: false
            minProperties: 1
            properties:
              density: {$ref: "#/$defs/pos"}
              visual_density: {$ref: "#/$defs/pos"}
              torso: {$ref: "#/$defs/body_torso"}
              hip: {$ref: "#/$defs/body_hip"}
              load: {$ref: "#/$defs/body_load"}
              root: {$ref: "#/$defs/body_root"}
              visual: {$ref: "#/$defs/body_visual"}
              contact: {$ref: "#/$defs/body_contact"}
              leg: {$ref: "#/$defs/body_leg"}
              muscle: {$ref: "#/$defs/body_muscle"}
              legs:
                type: object
                additionalProperties: false
                properties:
                  rb: {$ref: "#/$defs/leg_change"}
                  rf: {$ref: "#/$defs/leg_change"}
                  lb: {$ref: "#/$defs/leg_change"}
                  lf: {$ref: "#/$defs/leg_change"}
              muscles:
                type: object
                additionalProperties: false
                patternProperties:
                  "^(rb|rf|lb|lf)_[0-2]$":
                    type: object
                    additionalProperties: false
                    minProperties: 1
                    properties:
                      force_scale: {$ref: "#/$defs/nonneg"}
                      tendon_stiffness: {$ref: "#/$defs/nonneg"}
  task:
    type: object
    additionalProperties: false
    required: [cyclical, p2p]
    properties:
      cyclical:
        type: object
        additionalProperties: false
        required: [duration_s, frequency_hz, phase_rad, thigh_range, shin_range]
        properties:
          duration_s: {$ref: "#/$defs/pos"}
          frequency_hz: {$ref: "#/$defs/pos"}
          phase_rad: {type: number}
          thigh_range: {$ref: "#/$defs/range"}
          shin_range: {$ref: "#/$defs/range"}
          joints: {$ref: "#/$defs/task_joints_phased"}
      p2p:
        type: object
        additionalProperties: false
        required: [duration_s, n_targets, thigh_range, shin_range, smoothing_s, smoothing,
                   refilter_second_pair, thigh_targets]
        properties:
          duration_s: {$ref: "#/$defs/pos"}
          n_targets: {$ref: "#/$defs/posint"}
          thigh_range: {$ref: "#/$defs/range"}
          shin_range: {$ref: "#/$defs/range"}
          smoothing_s: {$ref: "#/$defs/nonneg"}
          joints: {$ref: "#/$defs/task_joints"}
          smoothing:
            description: the smoothing_s window as a centred moving average, or run forward
              and backward (scipy's filtfilt, odd padding) as the authors' code does
            enum: [moving_average, filtfilt]
          refilter_second_pair:
            description: the second diagonal pair (RF, LB) takes the first pair's smoothed
              targets smoothed once more (the authors' code), instead of the same targets
            type: boolean
          thigh_targets:
            description: the thigh targets drawn per case (and anew for the backward test),
              or once per run, the same in every case and in the backward test (the authors'
              code); the shin targets are drawn per case either way
            enum: [per_case, per_run]
  babble:
    type: object
    additionalProperties: false
    required: [duration_s, switch_rate_hz, low, high]
    properties:
      duration_s: {$ref: "#/$defs/pos"}
      switch_rate_hz: {$ref: "#/$defs/pos"}
      low: {type: number, minimum: 0, maximum: 1}
      high: {type: number, minimum: 0, maximum: 1}
  ann:
    type: object
    additionalProperties: false
    required: [hidden_single, hidden_multi, activation, lr, val_fraction, patience, batch_size,
               batch_block, epochs_babble, epochs_refine, single_row_stride, keep_start,
               reset_optimizer]
    properties:
      activation:
        description: the hidden layer's activations of a configuration that names none;
          linear (the paper's) makes the whole net affine, trained from each minibatch's
          moments and run as its affine export; tanh and logistic train on ordinary minibatch
          gradients and run as the net itself
        enum: [linear, tanh, logistic]
      nonlinear:
        description: what a tanh or logistic net trains with in place of hidden_single,
          hidden_multi, batch_size, epochs_babble and epochs_refine (absent, those)
        type: object
        additionalProperties: false
        required: [hidden_single, hidden_multi, batch_size, epochs_babble, epochs_refine]
        properties:
          hidden_single: {$ref: "#/$defs/posint"}
          hidden_multi: {$ref: "#/$defs/posint"}
          batch_size: {$ref: "#/$defs/posint"}
          epochs_babble: {$ref: "#/$defs/posint"}
          epochs_refine: {$ref: "#/$defs/posint"}
      hidden_single: {$ref: "#/$defs/posint"}
      hidden_multi: {$ref: "#/$defs/posint"}
      lr: {$ref: "#/$defs/pos"}
      val_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      patience: {$ref: "#/$defs/posint"}
      batch_size: {$ref: "#/$defs/posint"}
      batch_block: {$ref: "#/$defs/posint"}
      epochs_babble: {$ref: "#/$defs/posint"}
      epochs_refine: {$ref: "#/$defs/posint"}
      single_row_stride:
        description: the single net trains and validates on every n-th row of its shuffled
          split (1 every row; the authors' code 20); the per-leg nets on every row
        $ref: "#/$defs/posint"
      keep_start:
        description: the starting weights of a training call are a candidate for the kept
          best-validation weights (false, as Keras's checkpoint does, keeps the best epoch)
        type: boolean
      reset_optimizer:
        description: every training call starts Adam afresh (the authors' code recompiles
          the net), instead of continuing its moments
        type: boolean
  feedback:
    type: object
    additionalProperties: false
    required: [kp, ki, kd]
    properties: {kp: {type: number}, ki: {type: number}, kd: {type: number}}
  learn:
    type: object
    additionalProperties: false
    required: [refinements, scaling_case, error_window, keep_every_attempt, scaling_babbling,
               scaling_seed, touch_scale, targets]
    properties:
      refinements: {$ref: "#/$defs/nonnegint"}
      scaling_case: {$ref: "#/$defs/case_name"}
      scaling_babbling:
        description: the babbling that sets the input scaling, one per curriculum and seed,
          or one shared by every run (the authors' code), drawn with scaling_seed
        enum: [per_run, shared]
      scaling_seed: {$ref: "#/$defs/nonnegint"}
      touch_scale:
        description: each touch input divided by its own spread, or all four by the mean of
          their spreads (the authors' code)
        enum: [per_sensor, mean]
      targets:
        description: an attempt's training targets are the activations the simulator applied
          (clipped to [0, 1]) or the net's raw outputs (the authors' code)
        enum: [applied, raw]
      error_window: {type: number, exclusiveMinimum: 0, maximum: 1}
      keep_every_attempt:
        description: keep every attempt's per-step record (default only each case's first
          attempt after babbling and its last; the errors of every attempt stay in the tables)
        type: boolean
      data:
        description: the data policy, which of the rows gathered so far each retraining
          reads (docs/methods.md, Data policies); policy is that of a configuration naming
          none (absent, keep_all), the numbers those of every configuration using the policy
        type: object
        additionalProperties: false
        required: [policy]
        properties:
          policy:
            description: every row (the paper's), the newest window_rows, or every row
              weighted by 0.5 ** (age in rows / half_life_rows)
            enum: [keep_all, window, decay]
          window_rows: {type: integer, minimum: 1}
          half_life_rows: {type: number, exclusiveMinimum: 0}
  seeds:
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/nonnegint"}
  jobs:
    description: how runs are packed into jobs (no result depends on it)
    type: object
    additionalProperties: false
    required: [seeds_per_job]
    properties:
      seeds_per_job:
        description: seeds one babbling, learning or backward job runs in turn (seed s in chunk s // n)
        type: integer
        minimum: 1
  curricula:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
    additionalProperties:
      type: array
      minItems: 1
      items: {$ref: "#/$defs/curriculum_stage"}
  study:
    type: object
    additionalProperties: false
    required: [curricula, tasks, configurations]
    properties:
      curricula: {type: array, minItems: 1, uniqueItems: true, items: {type: string}}
      tasks: {type: array, minItems: 1, uniqueItems: true, items: {enum: [cyclical, p2p]}}
      configurations:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [feedback, tactile, ann]
          properties:
            feedback: {type: boolean}
            tactile: {type: boolean}
            ann: {enum: [single, multi, hybrid]}
            activation:
              description: the map's form (absent, ann.activation's)
              enum: [linear, tanh, logistic]
            data:
              description: the data policy (absent, learn.data.policy's)
              enum: [keep_all, window, decay]
  ceiling:
    description: the learnable-ceiling reference (docs/methods.md) of the runs of these seeds
    type: object
    additionalProperties: false
    required: [seeds, activation, hidden_units, max_epochs, batch_size]
    properties:
      seeds:
        type: array
        uniqueItems: true
        items: {$ref: "#/$defs/nonnegint"}
      activation: {enum: [tanh, logistic]}
      hidden_units:
        description: in all, split evenly over a per-leg net's legs
        $ref: "#/$defs/posint"
      max_epochs: {$ref: "#/$defs/posint"}
      batch_size: {$ref: "#/$defs/posint"}
  audit:
    type: object
    additionalProperties: false
    required: [n_postures, hold_s, grid, limit_margin, seed]
    properties:
      n_postures: {$ref: "#/$defs/posint"}
      hold_s: {$ref: "#/$defs/pos"}
      grid: {$ref: "#/$defs/posint"}
      limit_margin: {$ref: "#/$defs/nonneg"}
      seed: {$ref: "#/$defs/nonnegint"}
  injury:
    description: the injury study's analysis (config/injury.yaml; the default study has none)
    type: object
    additionalProperties: false
    required: [curriculum, control, tolerance, margin, alpha]
    properties:
      curriculum: {type: string}
      control: {type: string}
      tolerance: {type: number, exclusiveMinimum: 0}
      margin: {type: number, exclusiveMinimum: 0}
      alpha: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      refinements:
        description: the refinements of every stage from the injury's onset on, in the injury
          curriculum and the same stages of its control; absent or null, learn.refinements.
          A longer budget only appends attempts to the onset stage (the first ones are
          bit for bit those of a shorter one)
        type: [integer, "null"]
        minimum: 0
  paper:
    type: object
    additionalProperties: false
    required: [authors_median_deg, authors_worst_median_deg, replication]
    properties:
      authors_median_deg: {$ref: "#/$defs/authors_deg"}
      authors_worst_median_deg: {$ref: "#/$defs/authors_deg"}
      replication:
        type: object
        additionalProperties: false
        required: [tolerance, resamples, seed]
        properties:
          tolerance: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
          resamples: {$ref: "#/$defs/posint"}
          seed: {$ref: "#/$defs/nonnegint"}
  render:
    type: object
    additionalProperties: false
    required: [width, height, fps, crf, preset, camera, light_height, floor, quality, plot_leg,
               plot_height, filmstrip_every_s, filmstrip_width, videos]
    properties:
      width: {$ref: "#/$defs/even_px"}
      height: {$ref: "#/$defs/even_px"}
      fps: {$ref: "#/$defs/pos"}
      crf: {type: integer, minimum: 0, maximum: 51}
      preset:
        enum: [ultrafast, superfast, veryfast, faster, fast, medium, slow, slower, veryslow]
      camera:
        type: object
        additionalProperties: false
        required: [distance, azimuth_deg, elevation_deg, lookat]
        properties:
          distance: {$ref: "#/$defs/pos"}
          azimuth_deg: {type: number}
          elevation_deg: {type: number, exclusiveMinimum: -90, exclusiveMaximum: 90}
          lookat: {$ref: "#/$defs/triple"}
      light_height: {$ref: "#/$defs/pos"}
      floor:
        type: object
        additionalProperties: false
        required: [square, rgb1, rgb2]
        properties:
          square: {$ref: "#/$defs/pos"}
          rgb1: {$ref: "#/$defs/rgb"}
          rgb2: {$ref: "#/$defs/rgb"}
      quality:
        type: object
        additionalProperties: false
        required: [shadows, shadowsize, offsamples, numslices, numstacks]
        properties:
          shadows: {type: boolean}
          shadowsize: {$ref: "#/$defs/posint"}
          offsamples: {$ref: "#/$defs/nonnegint"}
          numslices: {type: integer, minimum: 3}
          numstacks: {type: integer, minimum: 2}
      plot_leg: {enum: [rb, rf, lb, lf]}
      plot_height: {$ref: "#/$defs/even_px"}
      filmstrip_every_s: {$ref: "#/$defs/pos"}
      filmstrip_width: {$ref: "#/$defs/even_px"}
      videos:
        type: object
        additionalProperties: false
        required: [curriculum, seed, best, worst]
        properties:
          curriculum: {type: string}
          seed: {$ref: "#/$defs/nonnegint"}
          best: {$ref: "#/$defs/configuration_name"}
          worst: {$ref: "#/$defs/configuration_name"}
