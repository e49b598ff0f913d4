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

claims:
  registry: config/claims.yaml
