$schema: "https://json-schema.org/draft/2020-12/schema"
title: Configuration of the isolator reproduction pipeline
description: >
  Units are millimetres, newtons, N/mm and degrees. Defaults are the paper's inputs
  (Sec. 4.1 and Sec. 4.3). Unknown keys are rejected.
type: object
additionalProperties: false
$defs:
  vec3:
    type: array
    items: {type: number}
    minItems: 3
    maxItems: 3
  pose:
    type: object
    additionalProperties: false
    required: [P, euler_deg]
    properties:
      P:
        $ref: "#/$defs/vec3"
        description: platform position (P_x, P_y, P_z) in mm
      euler_deg:
        $ref: "#/$defs/vec3"
        description: Euler angles (alpha, beta, gamma) of Eq. 17 in degrees, each in [-90, 90]
        items: {type: number, minimum: -90, maximum: 90}
  interval:
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 2
  joints6x3:
    type: array
    minItems: 6
    maxItems: 6
    items:
      $ref: "#/$defs/vec3"
properties:
  geometry:
    type: object
    additionalProperties: false
    default: {}
    properties:
      variant:
        enum: [paper_table, paper_formula, custom]
        default: paper_table
        description: joint coordinates from the Sec. 4.1 table, the Sec. 2.2 formulas, or given explicitly
      name:
        type: string
        pattern: "^[A-Za-z][A-Za-z0-9_]*$"
        not: {enum: [paper_table, paper_formula, control, custom]}
        description: label of a custom geometry (letters, digits, underscores); singularity.geometries may name it
      h: {type: number, exclusiveMinimum: 0, default: 100, description: isolator height in mm}
      u: {type: number, exclusiveMinimum: 0, default: 77, description: platform centre-to-boundary distance in mm}
      d: {type: number, exclusiveMinimum: 0, default: 225, description: base centre-to-boundary distance in mm}
      s: {type: number, exclusiveMinimum: 0, default: 9, description: platform/base to joint centre distance in mm}
      theta_deg:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 90
        default: 34
        description: outrigger angle to the horizontal plane in degrees, in (0, 90)
      joints:
        type: object
        additionalProperties: false
        required: [a, b]
        description: explicit joints for variant custom, mm
        properties:
          a: {$ref: "#/$defs/joints6x3", description: six platform joints (x, y, z) in mm}
          b: {$ref: "#/$defs/joints6x3", description: six base joints (x, y, z) in mm}
  stiffness:
    type: object
    additionalProperties: false
    default: {}
    properties:
      k_s: {type: number, exclusiveMinimum: 0, default: 337, description: oblique-spring stiffness in N/mm}
      k_m: {type: number, exclusiveMinimum: 0, default: 84, description: metal-rubber stiffness in N/mm}
      rated_load: {type: number, exclusiveMinimum: 0, default: 2000, description: rated load in N}
      theta_sweep_deg:
        type: object
        additionalProperties: false
        default: {start: 10, stop: 80, num: 281}
        description: outrigger angles of the Fig. 6 sweep, degrees
        properties:
          start: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90, default: 10}
          stop: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90, default: 80}
          num: {type: integer, minimum: 2, maximum: 100000, default: 281}
  poses:
    type: object
    additionalProperties: false
    default: {}
    properties:
      test_pose:
        $ref: "#/$defs/pose"
        default: {P: [5, 15, 100], euler_deg: [8, -5, 10]}
      initial_guess:
        $ref: "#/$defs/pose"
        default: {P: [9, 4, 90], euler_deg: [11.5, 17, -11.5]}
  fk:
    type: object
    additionalProperties: false
    default: {}
    properties:
      tolerance:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 1.0e-4
        description: termination tolerance on max |f_i| ("esp" of Sec. 4.3)
      max_iter: {type: integer, minimum: 1, maximum: 100000, default: 100, description: iteration limit}
  workspace:
    type: object
    additionalProperties: false
    default: {}
    description: random poses of the timing study (isolator.workspace.sample_poses)
    properties:
      position_box:
        type: object
        additionalProperties: false
        required: [x, y, z]
        default: {x: [-20, 20], y: [-20, 20], z: [90, 110]}
        description: position box, mm; each axis [low, high] with low < high
        properties:
          x: {$ref: "#/$defs/interval", description: "[low, high] of P_x in mm"}
          y: {$ref: "#/$defs/interval", description: "[low, high] of P_y in mm"}
          z: {$ref: "#/$defs/interval", description: "[low, high] of P_z in mm"}
      orientation_bound_deg:
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 90
        default: 12
        description: each Euler angle of Eq. 17 uniform in [-bound, bound] degrees, bound in (0, 90)
      leg_range_mm:
        $ref: "#/$defs/interval"
        default: [147.1, 172.9]
        description: "[l_min, l_max] of every leg length in mm (Sec. 4.1); poses outside are rejected"
      seed: {type: integer, minimum: 0, default: 20230201, description: "root seed; chunk i uses SeedSequence(seed).spawn(n_chunks)[i]"}
  reach:
    type: object
    additionalProperties: false
    default: {}
    description: >-
      workspace stage (issue 17, isolator.reach): certified volumes of the reachable workspace under
      workspace.leg_range_mm by adaptive cell subdivision, the orientation capability, singularity-free shares.
      Deterministic (no random numbers)
    properties:
      position:
        type: object
        additionalProperties: false
        default: {}
        description: subdivision of the constant-orientation workspace (mm^3)
        properties:
          base: {type: integer, minimum: 1, maximum: 64, default: 8, description: cells per axis at level 0}
          max_depth: {type: integer, minimum: 0, maximum: 20, default: 10, description: levels of halving}
          rel_gap: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.02, description: "stop when (upper - lower) <= rel_gap * upper"}
          max_cells: {type: integer, minimum: 8, maximum: 100000000, default: 2000000, description: stop before a level holds more cells}
      orientation:
        type: object
        additionalProperties: false
        default: {}
        description: subdivision of the orientation workspace in rotation-vector coordinates (deg^3; Lipschitz cell test)
        properties:
          base: {type: integer, minimum: 1, maximum: 64, default: 8, description: cells per axis at level 0}
          max_depth: {type: integer, minimum: 0, maximum: 20, default: 12, description: levels of halving}
          rel_gap: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.1, description: "stop when (upper - lower) <= rel_gap * upper"}
          max_cells: {type: integer, minimum: 8, maximum: 100000000, default: 2000000, description: stop before a level holds more cells}
      capability:
        type: object
        additionalProperties: false
        default: {}
        description: orientation capability psi* (Fibonacci sphere of axes, scan and bisection per axis)
        properties:
          n_axes: {type: integer, minimum: 4, maximum: 1000000, default: 2000, description: axes of the Fibonacci sphere}
          step_deg: {type: number, exclusiveMinimum: 0, default: 0.25, description: scan step in the angle, degrees}
          max_deg: {type: number, exclusiveMinimum: 0, maximum: 180, default: 90, description: scan limit, degrees}
          bisections: {type: integer, minimum: 0, maximum: 60, default: 30, description: bisection steps per axis}
      grid_resolution: {type: integer, minimum: 3, maximum: 401, default: 61, description: "nodes per axis of the conditioning grids (made odd)"}
  timing:
    type: object
    additionalProperties: false
    default: {}
    description: the fk_timing stage (claim F4)
    properties:
      n_chunks: {type: integer, minimum: 1, maximum: 10000, default: 20, description: number of shards}
      poses_per_chunk: {type: integer, minimum: 1, maximum: 10000000, default: 5000, description: poses per shard}
      methods:
        type: array
        minItems: 2
        uniqueItems: true
        items: {enum: [newton_dq, broyden, broyden_paper, newton_euler]}
        default: [newton_dq, broyden, broyden_paper, newton_euler]
        description: solvers with a lean compiled kernel (isolator.fk.methods.COMPILED_METHODS)
      perturbations:
        type: array
        uniqueItems: true
        default: [{name: perturbed, position_mm: 5, orientation_deg: 5}]
        description: initial guesses besides the paper's fixed one, the true pose moved by these amounts
        items:
          type: object
          additionalProperties: false
          required: [name, position_mm, orientation_deg]
          properties:
            name: {type: string, pattern: "^[a-z][a-z0-9_]*$", not: {const: paper}, description: guess kind label}
            position_mm: {type: number, minimum: 0, description: distance of the guessed position, mm}
            orientation_deg: {type: number, minimum: 0, exclusiveMaximum: 180, description: rotation angle of the guessed orientation, degrees}
      warmup: {type: integer, minimum: 0, maximum: 1000, default: 1, description: untimed solves per pose}
      repeats: {type: integer, minimum: 1, maximum: 1000, default: 3, description: timed solves per pose (median recorded)}
      sub_batches: {type: integer, minimum: 1, maximum: 10000, default: 10, description: slices of a chunk over which solvers are interleaved}
      same_pose:
        type: object
        additionalProperties: false
        default: {position_mm: 0.1, orientation_deg: 0.1}
        description: a converged solve farther than this from the true pose counts as another pose
        properties:
          position_mm: {type: number, exclusiveMinimum: 0, default: 0.1, description: mm}
          orientation_deg: {type: number, exclusiveMinimum: 0, default: 0.1, description: degrees}
      condition_bins: {type: integer, minimum: 1, maximum: 100, default: 4, description: quantile bins of the Jacobian condition number}
      bootstrap:
        type: object
        additionalProperties: false
        default: {resamples: 100, level: 0.95, seed: 1}
        description: percentile bootstrap of the speed ratios over poses
        properties:
          resamples: {type: integer, minimum: 1, maximum: 100000, default: 100}
          level: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.95}
          seed: {type: integer, minimum: 0, default: 1}
      paper_case_repeats: {type: integer, minimum: 1, maximum: 10000000, default: 10000, description: timed single solves of the paper's test case}
      tracking:
        type: object
        additionalProperties: false
        default: {duration_s: 1.0, rate_hz: 1000, fill: 0.4}
        description: the tracking case, FK along a Lissajous path through the workspace (isolator.workspace.lissajous_path), each solve from the previous answer
        properties:
          duration_s: {type: number, exclusiveMinimum: 0, maximum: 1000, default: 1.0, description: length of the path, s (one period of its 1 Hz component)}
          rate_hz: {type: number, exclusiveMinimum: 0, maximum: 1000000, default: 1000, description: sampling rate, Hz (duration_s * rate_hz >= 2 poses)}
          fill: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.4, description: share of the position box half-widths and of the Euler bound the path spans}
  singularity:
    type: object
    additionalProperties: false
    default: {}
    description: singularity analysis of Sec. 5 (Eqs. 47-50, Figs. 12-13)
    properties:
      geometries:
        type: array
        items: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
        minItems: 1
        uniqueItems: true
        default: [paper_table, paper_formula, control]
        description: joint sets whose exact locus polynomials are derived (paper_table = Sec. 4.1 table, paper_formula = Sec. 2.2 formulas, control = generic control, or the name of a custom geometry)
      control:
        type: object
        additionalProperties: false
        default: {perturbation_mm: 1.0, seed: 20230562}
        description: generic control design, the table joints moved by seeded multiples of 0.1 mm
        properties:
          perturbation_mm: {type: number, exclusiveMinimum: 0, maximum: 50, default: 1.0, description: largest joint-coordinate change in mm}
          seed: {type: integer, minimum: 0, default: 20230562}
      formula_direct_cases:
        type: array
        items: {type: string, pattern: "^fig1[23][a-z]$"}
        default: [fig12a]
        description: cases of the formula geometry also expanded by the exact 8x8 determinant (besides the certificate)
      fig12_orientations:
        type: object
        default: {a: [0, 0, 0], b: [8, -5, 10], c: [11.5, 17, -11.5], d: [30, -25, 40]}
        description: Fig. 12 panels, Euler angles (alpha, beta, gamma) of Eq. 17 in degrees, keyed by a single letter
        propertyNames: {pattern: "^[a-z]$"}
        minProperties: 1
        additionalProperties:
          $ref: "#/$defs/vec3"
          items: {type: number, minimum: -90, maximum: 90}
      fig13_positions:
        type: object
        default: {a: [0, 0, 100], b: [5, 15, 100], c: [9, 4, 90], d: [20, -10, 110]}
        description: Fig. 13 panels, platform positions (P_x, P_y, P_z) in mm, keyed by a single letter
        propertyNames: {pattern: "^[a-z]$"}
        minProperties: 1
        additionalProperties: {$ref: "#/$defs/vec3"}
      quaternion_max_denominator:
        type: integer
        minimum: 10
        maximum: 1000000000
        default: 1000
        description: denominator bound of the stereographic coordinates of the exact unit quaternions of Fig. 12
      surface_geometries:
        type: array
        items: {type: string, pattern: "^[A-Za-z][A-Za-z0-9_]*$"}
        uniqueItems: true
        default: [paper_table]
        description: geometries whose loci are sampled (one surface job per case and geometry); the first is drawn in Figs. 12-13
      position_box_mm:
        type: object
        additionalProperties: false
        default: {x: [-150, 150], y: [-150, 150], z: [0, 250]}
        description: position box of the Fig. 12 grids, mm
        properties:
          x: {$ref: "#/$defs/interval"}
          y: {$ref: "#/$defs/interval"}
          z: {$ref: "#/$defs/interval"}
      orientation_box_deg:
        type: number
        exclusiveMinimum: 0
        maximum: 180
        default: 90
        description: half-width of the rotation-vector box of the Fig. 13 grids, degrees
      grid_resolution: {type: integer, minimum: 8, maximum: 512, default: 96, description: grid points per axis of every surface grid}
      check_points: {type: integer, minimum: 1, maximum: 100000, default: 200, description: grid points checked against direct determinants}
      relation_poses: {type: integer, minimum: 1, maximum: 1000000, default: 200, description: random poses of the numeric check of det J_x^q = 2^13 det J_line}
      conditioning:
        type: object
        additionalProperties: false
        default: {}
        description: conditioning of the normalised 6x6 line Jacobian
        properties:
          samples: {type: integer, minimum: 1, maximum: 10000000, default: 2000, description: random workspace poses}
          exact_samples: {type: integer, minimum: 0, maximum: 10000, default: 12, description: random rational poses with exact determinants}
          workspace_mm: {type: number, exclusiveMinimum: 0, default: 10, description: position half-width around the nominal position, mm}
          workspace_deg: {type: number, exclusiveMinimum: 0, maximum: 180, default: 10, description: rotation-vector half-width, degrees}
          path_points: {type: integer, minimum: 2, maximum: 100000, default: 101, description: points from the untwisted to the test orientation}
          deltas_mm:
            type: array
            items: {type: number, exclusiveMinimum: 0, maximum: 10}
            minItems: 1
            default: [1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1, 1.0]
            description: joint-coordinate perturbations, mm
      margins:
        type: object
        additionalProperties: false
        default: {}
        description: distance from the nominal position to the singular set versus orientation magnitude
        properties:
          magnitudes_deg:
            type: array
            items: {type: number, minimum: 0, maximum: 180}
            minItems: 1
            default: [0, 0.5, 1, 2, 5, 10, 15, 20, 30, 45]
            description: rotation angles about the axes of the test and initial-guess orientations, degrees
          directions: {type: integer, minimum: 6, maximum: 100000, default: 300, description: search directions (Fibonacci sphere)}
          position_max_mm: {type: number, exclusiveMinimum: 0, default: 200, description: position search radius, mm}
          rotation_max_deg: {type: number, exclusiveMinimum: 0, maximum: 180, default: 90, description: rotation search radius, degrees}
      seed: {type: integer, minimum: 0, default: 5, description: seed of every random sample of the stage}
  design:
    type: object
    additionalProperties: false
    default: {}
    description: >-
      design_study stage (beyond the paper): sweep of the joint-layout family of isolator.geometry.layout_family
      in the installation envelope of geometry (h, u, d, s), and the recommended layout
    properties:
      alpha_deg:
        type: object
        additionalProperties: false
        required: [start, stop, num]
        default: {start: 0, stop: 60, num: 25}
        description: platform pair half-angles alpha, degrees in [0, 60] (paper layout 30)
        properties:
          start: {type: number, minimum: 0, maximum: 60}
          stop: {type: number, minimum: 0, maximum: 60}
          num: {type: integer, minimum: 1, maximum: 1000}
      beta_deg:
        type: object
        additionalProperties: false
        required: [start, stop, num]
        default: {start: 0, stop: 60, num: 25}
        description: base pair half-angles beta, degrees in [0, 60] (paper layout 30)
        properties:
          start: {type: number, minimum: 0, maximum: 60}
          stop: {type: number, minimum: 0, maximum: 60}
          num: {type: integer, minimum: 1, maximum: 1000}
      theta_deg:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
        default: [14, 24, 34, 44, 54]
        description: outrigger angles of Sec. 2.2, degrees, one shard of the sweep each (geometry.theta_deg is always added)
      workspace_samples: {type: integer, minimum: 1, maximum: 1000000, default: 200, description: poses of the workspace box scored per layout}
      seed: {type: integer, minimum: 0, default: 20230309, description: seed of the workspace sample}
      balance_tolerance:
        type: number
        exclusiveMinimum: 0
        default: 0.1
        description: a layout is balanced if |max(K_xx, K_yy) / K_zz - 1| is at most this (the balance k_z = max(k_x, k_y) of Eq. 44)
      min_joint_spacing_mm: {type: number, minimum: 0, default: 20, description: a layout is feasible if no two platform (base) joints are closer, mm}
      max_outrigger_misalignment_deg:
        type: [number, "null"]
        minimum: 0
        default: null
        description: optional feasibility limit on the angle between a leg and its joints' offset direction (null = no limit), degrees
      round_mm: {type: number, exclusiveMinimum: 0, default: 0.01, description: the recommended joints are rounded to multiples of this, mm}
      conditioning_map:
        type: object
        additionalProperties: false
        default: {}
        description: inverse condition number on two planes through the nominal pose, paper and recommended layouts
        properties:
          resolution: {type: integer, minimum: 2, maximum: 2000, default: 61, description: points per axis}
          position_mm: {type: number, exclusiveMinimum: 0, default: 20, description: half-width of the x-y plane at z = h, mm}
          orientation_deg: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90, default: 12, description: half-width of the alpha-beta plane, degrees}
      timing:
        type: object
        additionalProperties: false
        default: {}
        description: sizes of the timing study rerun on the recommended layout (other timing keys as in timing)
        properties:
          n_chunks: {type: integer, minimum: 1, maximum: 10000, default: 4, description: number of shards}
          poses_per_chunk: {type: integer, minimum: 1, maximum: 10000000, default: 2500, description: poses per shard}
          paper_case_repeats: {type: integer, minimum: 1, maximum: 10000000, default: 2000, description: timed solves of the test case}
  assembly_modes:
    type: object
    additionalProperties: false
    default: {}
    description: the assembly_modes stage (issue 14, beyond the paper), every pose with the same leg lengths
    properties:
      layouts:
        type: array
        minItems: 1
        uniqueItems: true
        items: {enum: [paper_table, paper_formula, recommended]}
        default: [paper_table, paper_formula, recommended]
        description: layouts studied (recommended is the design study's results/design/recommended.yaml)
      n_chunks: {type: integer, minimum: 1, maximum: 10000, default: 4, description: shards per layout, each the first poses of one timing chunk (at most the timing study's n_chunks)}
      poses_per_chunk: {type: integer, minimum: 1, maximum: 1000000, default: 50, description: poses per shard}
  claims:
    type: object
    additionalProperties: false
    default: {}
    properties:
      registry:
        type: string
        default: config/claims.yaml
        description: claims registry with the paper's values (paper values only)
      errata:
        type: string
        default: config/errata.yaml
        description: errata registry (alternative readings of the paper; each is re-decided by the stages, never asserted)
