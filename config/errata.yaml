# Errata registry: alternative readings of the paper (Zheng et al., Symmetry 2023, 15, 562).
#
# An erratum here is a HYPOTHESIS, never a result: the stage that decides each claim listed under
# `claims` re-computes that claim under the reading (key `key` in the stage's verdicts, field `under`)
# with the SAME tolerance as its printed verdict; the claims stage merges them into
# results/claims/claims.csv (columns reproduced_under, error_under) and results/claims/errata.csv
# (which claims each erratum rescues and which it breaks). An erratum that breaks a claim it touches is
# not "in force" for the paper as a whole. Paper values live only in config/claims.yaml.
#
# Keys: id (E1, ...), key (the reading's name in the stages' verdicts), location (where in the paper),
# printed (what the paper prints), reading (the alternative, one precise statement), plausible (why:
# another equation of the paper, a printed number), claims (every claim the reading touches).
errata:
  - id: E1
    key: x_qd_qr
    location: "Sec. 3.3, Eqs. 28-30 and the numeric Q_i blocks of Sec. 4.3"
    printed: "x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0): q_r first"
    reading: "x = (q_d, q_r) in Eqs. 28-30: block 11 of Q_i is the q_d-q_d block, block 12 has rows q_d, columns q_r"
    plausible: "Eq. 28's first block is 8E, and 8E is exactly the q_d-q_d block of the Hessian of |2q_d + q_r a - b q_r|^2"
    claims: [M1, K6, K7, K8]
  - id: E2
    key: det_leg_block
    location: "Sec. 5, Eq. 47 and the sentence after it"
    printed: "J_l^q = 2 diag(l_1, ..., l_6, 0, 0) and 'obviously det(J_l^q) != 0'"
    reading: "det(J_l^q) means the determinant of the 6 x 6 leg block of J_l^q in Eq. 47, 2^6 l_1 ... l_6"
    plausible: "the two constraint rows of Eq. 47 are zero, so the 8 x 8 determinant is 0 for every pose; the leg block is the only part whose determinant can be the non-zero one the sentence relies on"
    claims: [J1]
  - id: E3
    key: sin_for_cos_l0
    location: "Sec. 4.1, the initial outrigger length"
    printed: "l_i = h / cos(theta) - 2 s ~ 160 mm"
    reading: "sin(theta) for cos(theta) in l_i = h/cos(theta) - 2s, i.e. l_i = h / sin(theta) - 2 s"
    plausible: "theta is the outrigger's angle to the horizontal plane (Sec. 2.2), so a leg spanning the height h has length h / sin(theta); the printed h / cos(theta) - 2 s gives 102.6 mm"
    claims: [S5]
  - id: E4
    key: stroke_over_sin
    location: "Sec. 4.1, the leg-length range"
    printed: "l_i ~ 147.1 ~ 172.9 mm from the deformation +-7.2 mm 'according to the angle relationship'"
    reading: "the leg range is l0 -+ delta / sin(theta) with the printed l0 = 160 mm and delta = 7.2 mm (S5, S3 as printed)"
    plausible: "the printed half-range 12.90 mm equals 7.2 / sin(34 deg) = 12.88 mm; the geometry of a leg at angle theta gives a change of about delta sin(theta) instead"
    claims: [S4]
  - id: E5
    key: radius_rounded
    location: "Sec. 4.1, the joint table (from the Sec. 2.2 formulas)"
    printed: "joint coordinates to 0.1 mm, e.g. a_2 = (73.2, -42.2, -5)"
    reading: "the radii u + s cos(theta) and d - s cos(theta) were rounded to 0.1 mm before the projection on the six joint directions"
    plausible: "the exact radius 84.46 mm gives 84.46 cos(30 deg) = 73.146, printed 73.2; the rounded radius 84.5 gives 73.18"
    claims: [G1]
  - id: E6
    key: iterates_with_x0
    location: "Sec. 4.4, the iteration counts of Newton's methods"
    printed: "rotation-matrix Newton 7 iterations, dual-quaternion Newton 10 iterations"
    reading: "an iteration count is the number of iterates including the initial guess x_0 (updates + 1), for both methods"
    plausible: "the paper does not say whether x_0 is counted (Sec. 4.3 speaks of 'fifteen iterations' and '19 iterative steps' for one run); numbering the initial guess as iterate 1 is a common convention, and one counting must apply to both methods"
    claims: [F2, F3]
  - id: E7
    key: euler_radians
    location: "Sec. 4.3, Eq. 17 at the test pose and the initial guess"
    printed: "Euler angles (8, -5, 10) and (11.5, 17, -11.5), in degrees"
    reading: "the angles of Eq. 17 are read as radians (the same numbers), at the test pose and at the initial guess"
    plausible: "the printed R of the test pose is close to Eq. 17 evaluated with the angles in radians (max |diff| 0.0025) and far from it in degrees"
    claims: [K1, K2, K3, K4, K5, K9]
  - id: E8
    key: km_for_kd
    location: "Sec. 4.1, the isolator stiffness from Eqs. 41, 42, 45"
    printed: "the stiffness of the vibration isolator is 280 N/mm; the maximum static deformation is +-7.2 mm"
    reading: "the metal-rubber stiffness k_m = 84 N/mm stands for the outrigger stiffness k_n in Eq. 41 (k_z = 6 k_m sin(theta)), in place of k_d of Eq. 45"
    plausible: "6 k_m sin(34 deg) = 281.8 and 4 k_m cos(34 deg) = 278.6 N/mm are both near the printed 280, while k_d of Eq. 45 gives 125.3 N/mm"
    claims: [S2, S3, S4]
