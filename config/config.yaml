# Inputs of the paper (Sec. 4.1 and 4.3; `inputs:` of config/claims.yaml). Units: mm, N, N/mm, degrees.
# Every key is described, with its type, range and default, in workflow/schemas/config.schema.yaml.

geometry:
  variant: paper_table      # paper_table (Sec. 4.1 table as printed) | paper_formula (Sec. 2.2 formulas) | custom
  h: 100                    # isolator height, mm
  u: 77                     # platform centre-to-boundary distance, mm
  d: 225                    # base centre-to-boundary distance, mm
  s: 9                      # platform/base to spherical-joint centre, mm
  theta_deg: 34             # outrigger angle to the horizontal plane, degrees

stiffness:
  k_s: 337                  # oblique-spring stiffness, N/mm
  k_m: 84                   # annular metal-rubber stiffness, N/mm
  rated_load: 2000          # N
  theta_sweep_deg: {start: 10, stop: 80, num: 281}   # Fig. 6 abscissa

poses:
  test_pose: {P: [5, 15, 100], euler_deg: [8, -5, 10]}           # Sec. 4.3
  initial_guess: {P: [9, 4, 90], euler_deg: [11.5, 17, -11.5]}   # Sec. 4.3

fk:
  tolerance: 1.0e-4         # "esp" of Sec. 4.3, on max |f_i|
  max_iter: 100

workspace:                  # random poses of the timing study (isolator.workspace)
  position_box: {x: [-20, 20], y: [-20, 20], z: [90, 110]}   # mm, uniform
  orientation_bound_deg: 12 # each Euler angle of Eq. 17 uniform in [-bound, bound], degrees
  leg_range_mm: [147.1, 172.9]   # keep poses whose six leg lengths lie in this range (Sec. 4.1)
  seed: 20230201            # chunk i uses SeedSequence(seed).spawn(n_chunks)[i]

timing:                     # fk_timing stage (claim F4)
  n_chunks: 20
  poses_per_chunk: 5000
  methods: [newton_dq, broyden, broyden_paper, newton_euler]
  perturbations:            # initial guesses besides the paper's: the true pose moved by these amounts
    - {name: perturbed, position_mm: 5, orientation_deg: 5}
  warmup: 1                 # untimed solves per pose before the timed ones
  repeats: 3                # timed solves per pose; the median is recorded
  sub_batches: 10           # solvers interleaved over this many slices of a chunk
  same_pose: {position_mm: 0.1, orientation_deg: 0.1}   # converged farther than this = another pose
  condition_bins: 4         # quantile bins of the Jacobian condition number
  bootstrap: {resamples: 100, level: 0.95, seed: 1}
  paper_case_repeats: 10000 # timed single solves of the paper's test case
  tracking: {duration_s: 1, rate_hz: 1000, fill: 0.4}   # a 1 kHz Lissajous path, warm-started FK (inside the leg range)

claims:
  registry: config/claims.yaml
  errata: config/errata.yaml   # alternative readings, each re-decided by the stages (results/claims/errata.csv)

singularity:                # Sec. 5, Eqs. 47-50, Figs. 12-13 (keys described in the schema)
  geometries: [paper_table, paper_formula, control]   # exact polynomials for these joint sets
  control: {perturbation_mm: 1.0, seed: 20230562}     # generic control design: table joints moved by <= 1 mm
  formula_direct_cases: [fig12a]                      # formula-geometry cases also expanded by the 8x8 determinant
  fig12_orientations:       # Fig. 12 a-d: Euler angles (alpha, beta, gamma) of Eq. 17, degrees
    a: [0, 0, 0]            # untwisted
    b: [8, -5, 10]          # test-pose orientation (Sec. 4.3)
    c: [11.5, 17, -11.5]    # initial-guess orientation (Sec. 4.3)
    d: [30, -25, 40]        # a large orientation
  fig13_positions:          # Fig. 13 a-d: platform positions, mm
    a: [0, 0, 100]
    b: [5, 15, 100]
    c: [9, 4, 90]
    d: [20, -10, 110]
  quaternion_max_denominator: 1000   # exact unit quaternions by rounding stereographic coordinates
  surface_geometries: [paper_table]   # drawn in Figs. 12-13 (first entry); add control to sample it too
  position_box_mm: {x: [-150, 150], y: [-150, 150], z: [0, 250]}
  orientation_box_deg: 90   # rotation-vector half-width of the Fig. 13 boxes, degrees
  grid_resolution: 96
  check_points: 200         # grid points checked against direct determinants
  relation_poses: 200       # random poses of the numeric det-relation check
  conditioning:
    samples: 2000
    exact_samples: 12
    workspace_mm: 10
    workspace_deg: 10
    path_points: 101
    deltas_mm: [1.0e-6, 1.0e-5, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1, 1.0]
  margins:
    magnitudes_deg: [0, 0.5, 1, 2, 5, 10, 15, 20, 30, 45]
    directions: 200
    position_max_mm: 200
    rotation_max_deg: 90
  seed: 5

design:                     # design_study stage, beyond the paper (issue 9; keys described in the schema)
  alpha_deg: {start: 0, stop: 60, num: 25}   # platform pair half-angle (paper layout: 30)
  beta_deg: {start: 0, stop: 60, num: 25}    # base pair half-angle (paper layout: 30)
  theta_deg: [14, 24, 34, 44, 54]            # outrigger angles, one shard each
  workspace_samples: 200    # poses of the workspace box above, scored per layout
  seed: 20230309
  balance_tolerance: 0.1    # |max(K_xx, K_yy) / K_zz - 1| <= this
  min_joint_spacing_mm: 20
  max_outrigger_misalignment_deg: null
  round_mm: 0.01            # recommended joints rounded to this, mm
  conditioning_map: {resolution: 61, position_mm: 20, orientation_deg: 12}
  timing: {n_chunks: 4, poses_per_chunk: 2500, paper_case_repeats: 2000}

reach:                      # workspace stage, beyond the paper (issue 17; keys described in the schema)
  position: {base: 8, max_depth: 10, rel_gap: 0.02, max_cells: 2000000}      # constant-orientation volume, mm^3
  orientation: {base: 8, max_depth: 12, rel_gap: 0.1, max_cells: 2000000}    # rotation-vector volume, deg^3
  capability: {n_axes: 2000, step_deg: 0.25, max_deg: 90, bisections: 30}    # psi*, Fibonacci axes
  grid_resolution: 61       # nodes per axis of the conditioning grids (singularity-free shares, figures)

assembly_modes:             # every pose with the same leg lengths, beyond the paper (issue 14; keys in the schema)
  layouts: [paper_table, paper_formula, recommended]
  n_chunks: 4               # shards per layout: the first poses of timing chunks 0..n_chunks-1 (<= timing.n_chunks)
  poses_per_chunk: 50
