# The `quick` profile: the same pipeline at small sizes, for tests and a first look (minutes, not hours).
# Use with: .venv/bin/python -m snakemake --cores all --configfile config/quick.yaml
# Keys here override config/config.yaml; each stage adds its size knobs below.
stiffness:
  theta_sweep_deg: {start: 10, stop: 80, num: 71}
timing:
  n_chunks: 2
  poses_per_chunk: 100
  paper_case_repeats: 200
  bootstrap: {resamples: 50, level: 0.95, seed: 1}
singularity:
  geometries: [paper_table]   # the exact polynomials of the drawn layout only (the default adds formula, control)
  grid_resolution: 32
  check_points: 50
  relation_poses: 50
  conditioning: {samples: 200, exact_samples: 4, workspace_mm: 10, workspace_deg: 10, path_points: 21,
                 deltas_mm: [1.0e-6, 1.0e-3, 1.0]}
  margins: {magnitudes_deg: [0, 5, 10], directions: 60, position_max_mm: 200, rotation_max_deg: 90}
design:
  alpha_deg: {start: 0, stop: 60, num: 13}
  beta_deg: {start: 0, stop: 60, num: 13}
  theta_deg: [14, 34]
  workspace_samples: 50
  conditioning_map: {resolution: 21, position_mm: 20, orientation_deg: 12}
  timing: {n_chunks: 2, poses_per_chunk: 100, paper_case_repeats: 200}
reach:
  position: {rel_gap: 0.2, max_cells: 100000}
  orientation: {rel_gap: 0.4, max_cells: 50000}
  capability: {n_axes: 300, step_deg: 1.0, max_deg: 45, bisections: 12}
  grid_resolution: 21
assembly_modes:
  n_chunks: 1
  poses_per_chunk: 4
