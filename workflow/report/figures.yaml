# What the report shows, section by section (read by isolator.report.sections; workflow/rules/report.smk takes the
# files listed here as inputs when a stage of this workflow builds them).
#
# This file holds presentation metadata only: the paper's own captions (quoted from the paper text), which
# claims each stage and figure supports, which tables hold the numbers behind a figure, and how our plot
# differs from the paper's in presentation. No result lives here: verdicts, values and evidence come from
# the claims ledger (results/claims/claims.csv) when the report is built.
#
# findings:  the summary's "three most important findings", ranked by importance. Each names a topic (the
#            paper's statement, in plain words) and the claim ids that decide it; the report shows the
#            computed verdict and evidence sentence of each of those claims.
# sections:  one per stage, in reading order. Every claim id of config/claims.yaml belongs to exactly one
#            section (the ledger's evidence link points there; tests/report/test_sections.py checks the cover).
#   figures: id (the make target / file stem), paper figure number (null for ours), the paper's caption,
#            the claims it supports, its image, the tables behind it, presentation notes.
#   tables:  path, caption, optional `where` (column -> allowed values) and `columns` (subset to show).

findings:
  - topic: >-
      Speed: the paper's headline claim is that the enhanced Broyden iteration of Eq. 40 is faster than the
      rotation-matrix method and Newton-Raphson (by 680 % and 290 %) and converges in 19 steps.
    claims: [F4, F1]
  - topic: >-
      Singularity: the paper states that the orientation-singular locus never passes through the orientation
      origin, so a non-singular orientation space exists near it, and that the leg Jacobian is never singular.
    claims: [Y4, J1]
  - topic: >-
      Model and numbers: the paper rewrites the forward kinematics as quadratic forms x^T Q_i x / 2 + C_i and
      prints the rotation matrix of its test pose.
    claims: [M1, K1]

sections:
  - id: stiffness
    title: Stiffness sizing and dimensions
    paper: Sec. 2.2 and Sec. 4.1, Eqs. 41-45, Fig. 6
    claims: [S1, S2, S3, S4, S5, G1]
    notebook: results/notebooks/fig06_stiffness.ipynb
    figures:
      - id: fig06
        number: 6
        caption: The theoretical stiffness ratio curve for a three-dimensional vibration isolator.
        claims: [S1]
        image: results/figures/fig06.png
        tables:
          - path: results/stiffness/sizing.csv
            caption: The angles and ratios of Fig. 6 (rows of results/stiffness/sizing.csv; all rows below)
            where: {quantity: [theta_deg, theta_balanced_deg, theta_balanced_K_deg, r_k1, r_k2, K_ratio_x_z]}
        notes:
          - >-
            The paper plots the two ratios of Eq. 43 only; we add, dashed, the ratios of the diagonal of the
            stiffness matrix K = J^T diag(k_d) J at the nominal pose as an independent route, and mark the
            angle where r_k2 = 1 and the design angle.

  - id: ik
    title: Inverse kinematics at the test pose
    paper: Sec. 4.3, Eqs. 17, 20, 24, 27, 46
    claims: [K1, K2, K3, K4, K5, K9]
    tables:
      - path: results/ik/test_pose.json
        caption: The test pose and the initial guess, computed (results/ik/test_pose.json)

  - id: model
    title: The quadratic dual-quaternion model
    paper: Sec. 3.3 and Sec. 4.3, Eqs. 25-32
    claims: [M1, K6, K7, K8]
    tables:
      - path: results/model/q_block_summary.csv
        caption: >-
          Printed Q blocks against the derived ones for the printed joint table, per block, reading of x and
          joint (results/model/q_block_summary.csv, stated and swapped orders only)
        where: {geometry: [paper_table], reading: [stated_x, swapped_x]}
        max_rows: 72
      - path: results/model/structure.txt
        caption: Block structure of Eqs. 28-30 against the exact Hessians (results/model/structure.txt)

  - id: fk
    title: Forward kinematics by iteration
    paper: Sec. 3.4, Sec. 4.3-4.5, Eqs. 32-40, Figs. 9-11
    claims: [F1, F2, F3, F5]
    notebook: results/notebooks/fig09_11_convergence.ipynb
    tables:
      - path: results/fk/eq40_checks.csv
        caption: Consistency checks of Eq. 40 as printed (results/fk/eq40_checks.csv)
      - path: results/fk/operation_counts.csv
        caption: Operation counts per solver (results/fk/operation_counts.csv)
    figures:
      - id: fig09
        number: 9
        caption: Iterative process of 6-DOF all-metal vibration isolator.
        claims: [F1, F5]
        image: results/figures/fig09.png
        tables:
          - path: results/fk/convergence.csv
            caption: Convergence of the Broyden iterations (results/fk/convergence.csv)
            where: {method: [broyden_paper, broyden]}
            columns: [method, converged, iterations, final_residual, position_error_mm, orientation_error_deg, status]
        notes:
          - >-
            Left column: Eq. 40 exactly as printed; middle column: our corrected Broyden variant (not the
            paper's), shown for contrast. The paper shows one run only.
      - id: fig10
        number: 10
        caption: Iterative process of the traditional Euler angle method.
        claims: [F2]
        image: results/figures/fig10.png
        tables:
          - path: results/fk/convergence.csv
            caption: Convergence of Newton-Raphson on the rotation-matrix model (results/fk/convergence.csv)
            where: {method: [newton_euler]}
            columns: [method, converged, iterations, final_residual, position_error_mm, orientation_error_deg, status]
        notes:
          - >-
            We plot P (mm) and the Euler angles of Eq. 17 (degrees) against the update index, and the residual
            on a log scale; the paper's axes are not labelled with units.
      - id: fig11
        number: 11
        caption: Iterative process of the Newton-Raphson method.
        claims: [F3]
        image: results/figures/fig11.png
        tables:
          - path: results/fk/convergence.csv
            caption: Convergence of Newton-Raphson on the dual-quaternion model (results/fk/convergence.csv)
            where: {method: [newton_dq, scipy_hybr, scipy_lm]}
            columns: [method, converged, iterations, final_residual, position_error_mm, orientation_error_deg, status]
        notes:
          - >-
            Iterations are counted as updates (x_0 is the initial guess); the residual panel adds scipy's
            MINPACK solvers on the same equations for reference.

  - id: timing
    title: Timing of the solvers
    paper: Sec. 4.4, Abstract, Conclusion 2
    claims: [F4]
    notebook: results/notebooks/timing_study.ipynb
    tables:
      - path: results/timing/summary.csv
        caption: Convergence and time per solver over random poses, all condition-number bins (results/timing/summary.csv)
        where: {bin: [all]}
        columns: [guess, method, n, convergence_rate, converged_to_truth_rate, iterations_median, time_median_ns, time_p90_ns]
    figures:
      - id: timing
        number: null
        caption: null
        claims: [F4]
        image: results/figures/timing.png
        tables:
          - path: results/timing/paper_case.csv
            caption: The paper's test case timed with the same harness (results/timing/paper_case.csv)
          - path: results/timing/ratios.csv
            caption: Pairwise time ratios over all sampled poses (results/timing/ratios.csv)
            where: {bin: [all], subset: [all]}
          - path: results/timing/tracking.csv
            caption: >-
              A controller's case, beyond the paper: FK along a smooth path sampled at 1 kHz, each solve
              warm-started from the previous answer (results/timing/tracking.csv)
            columns: [method, poses, rate_hz, converged_share, on_path_share, updates_mean, updates_max, time_median_ns, time_api_us]
        notes:
          - >-
            The paper has no timing figure; it prints times (0.004 ms, 0.0312 ms, 0.0156 ms) measured in
            Mathematica. Ours are wall times of our implementations on the machine listed under Provenance.

  - id: singularity
    title: Singularity analysis
    paper: Sec. 5, Eqs. 47-50, Figs. 12-13
    claims: [J1, Y1, Y2, Y3, Y4, Y5]
    tables:
      - path: results/singularity/polynomials.csv
        caption: Exact locus polynomials per case and geometry, degree and term count (results/singularity/polynomials.csv)
      - path: results/singularity/origin_values.csv
        caption: det J_x^q at the orientation origin (results/singularity/origin_values.csv)
      - path: results/singularity/margins.csv
        caption: Distances to the singular set (results/singularity/margins.csv)
    figures:
      - id: fig12
        number: 12
        caption: Position-singularity vibration isolator for different orientations.
        claims: [Y1, Y3, Y5]
        image: results/figures/fig12.png
      - id: fig13
        number: 13
        caption: Orientation-singularity vibration isolator for different positions.
        claims: [Y2, Y4]
        image: results/figures/fig13.png

  - id: design
    title: A better-conditioned layout (beyond the paper)
    paper: >-
      not in the paper: the joint layout of Sec. 2.2 as one member of a family, in the same envelope (h, u, d, s) and
      with the stiffness balance of Eq. 44, and the paper's singularity and timing stages rerun on the recommended member
    claims: []
    notebook: results/notebooks/design_study.ipynb
    tables:
      - path: results/design/comparison.csv
        caption: >-
          The Sec. 4.1 table layout, the family member alpha = beta = 30 deg (the Sec. 2.2 formulas) and the recommended
          layout side by side: conditioning at the nominal pose and over the workspace sample, the stiffness matrix
          K = J^T diag(k_d) J at the nominal pose, leg lengths needed and joint spacings (results/design/comparison.csv)
      - path: results/design/recommended.yaml
        caption: >-
          The recommended layout as a config overlay; `isolator check --geometry results/design/recommended.yaml` and
          every stage of the pipeline accept it (results/design/recommended.yaml)
      - path: results/design/recommended/timing/summary.csv
        caption: >-
          The timing study of the FK solvers rerun on the recommended layout (design.timing sizes), all
          condition-number bins; the paper layout's is in the timing section (results/design/recommended/timing/summary.csv)
        where: {bin: [all]}
        columns: [guess, method, n, convergence_rate, converged_to_truth_rate, iterations_median, time_median_ns, time_p90_ns]
      - path: results/design/recommended/singularity/polynomials_recommended.csv
        caption: >-
          Exact locus polynomials of the Fig. 12-13 cases for the recommended layout, its joints as Rationals
          (results/design/recommended/singularity/polynomials_recommended.csv)
        columns: [case, kind, fixed, degree, terms, homogeneous, factors, identically_zero, det_relation_verified]
    figures:
      - id: design
        number: null
        caption: null
        claims: []
        image: results/figures/design.png
        tables:
          - path: results/design/sweep.csv
            caption: >-
              Candidate layouts of the sweep (feasible joint spacing, balanced stiffness, non-singular nominal pose), in
              sweep order; every layout is in results/design/sweep.csv
            where: {candidate: ["True"]}
            columns: [theta_deg, alpha_deg, beta_deg, inverse_condition_min, inverse_condition_nominal, K_balance,
                      K_rzrz, leg_length_min_mm, leg_length_max_mm, outrigger_misalignment_deg]
            max_rows: 40
        notes:
          - >-
            Our study, not the paper's. Worst-case inverse condition number of the normalised line Jacobian over the
            workspace sample, and max(K_xx, K_yy)/K_zz at the nominal pose, over the pair half-angles (alpha, beta);
            the paper's layout and the recommendation are marked.
          - >-
            The recommendation follows the constraints of the design brief only (envelope, stiffness balance, joint
            spacing, a non-singular nominal pose). It does not require straight outriggers: recommended.yaml's header
            and the notebook give its outrigger misalignment (the angle between a leg and the direction its joint
            offsets assume), and design.max_outrigger_misalignment_deg restricts it.
      - id: conditioning_map
        number: null
        caption: null
        claims: []
        image: results/figures/conditioning_map.png
        notes:
          - >-
            Inverse condition number on the x-y plane at z = h (R = I) and on the Euler alpha-beta plane at the
            nominal position, for the paper's table layout and the recommended one.
      - id: recommended_fig12
        number: null
        caption: null
        claims: []
        image: results/figures/recommended_fig12.png
        notes:
          - >-
            Fig. 12 redrawn for the recommended layout: the position-singular loci of the same four orientations,
            from its exact polynomials (compare Fig. 12 in the singularity section).
      - id: recommended_fig13
        number: null
        caption: null
        claims: []
        image: results/figures/recommended_fig13.png
        notes:
          - >-
            Fig. 13 redrawn for the recommended layout: the orientation-singular loci at the same four positions.

  - id: assembly_modes
    title: How many poses share these leg lengths?
    paper: >-
      not in the paper: every assembly mode of the forward kinematics of Eq. 32 by homotopy continuation, on the
      table, formula and recommended layouts, and what the paper's Newton-type solvers return among them
    claims: []
    notebook: results/notebooks/assembly_modes.ipynb
    tables:
      - path: results/assembly_modes/summary.csv
        caption: >-
          Per layout: sampled poses, paths of the start system, finite and real modes per leg vector, failed and
          singular paths, share of poses whose true pose is among the real modes, distance to the nearest other real
          mode (results/assembly_modes/summary.csv)
      - path: results/assembly_modes/paper_case.csv
        caption: >-
          Every real mode of the paper's test case (Sec. 4.3) on each layout, with its certificate and the solvers
          that reach it from the paper's initial guess (results/assembly_modes/paper_case.csv)
        columns: [layout, mode, P_x_mm, P_y_mm, P_z_mm, alpha_deg, beta_deg, gamma_deg, is_test_pose, condition, certified, unique_radius_mm, newton_from_paper_guess, n_complex, n_real]
    figures:
      - id: modes
        number: null
        caption: null
        claims: []
        image: results/figures/modes.png
        tables:
          - path: results/assembly_modes/shares.csv
            caption: >-
              Share of the converged answers of each solver and guess that are the true pose, another real mode,
              a certified point that is no mode found, or uncertified (results/assembly_modes/shares.csv)
        notes:
          - >-
            The paper returns one root from one guess and does not discuss assembly modes. The formula layout is
            architecture-singular (claim Y5's evidence): its poses with given leg lengths are not isolated, so it has
            no modes to count and its rows say so.

  - id: workspace
    title: How far can the isolator move?
    paper: >-
      not in the paper: its Sec. 6 and Conclusion 3 leave "the size of the orientation space" to further research and
      state that a non-singular orientation space exists near the orientation origin (claim Y4, decided in the
      singularity section); here the reachable workspace under the leg stroke of Sec. 4.1, its singularity-free part
      and the orientation capability, for the table, formula and recommended layouts
    claims: []
    notebook: results/notebooks/workspace.ipynb
    tables:
      - path: results/workspace/origin.csv
        caption: >-
          What the workspace numbers say about the paper's orientation origin, per layout and position: the inverse
          condition number at the origin, the orientation capability psi* (certified lower bound and upper bound) and
          its singularity-free part, and the finding computed from them, beside claim Y4's verdict
          (results/workspace/origin.csv)
      - path: results/workspace/summary.csv
        caption: >-
          Volumes of the constant-orientation workspace (mm^3, certified bounds ci_low/ci_high from cell subdivision)
          and of the orientation workspace (deg^3), the orientation capability and the share of each workspace in the
          singularity-free component of the pose (results/workspace/summary.csv)
        columns: [geometry, kind, orientation_deg, position_mm, volume_mm3, ci_low_mm3, ci_high_mm3, volume_deg3,
                  ci_low_deg3, ci_high_deg3, capability_low_deg, capability_deg, singular_free_capability_deg,
                  singular_free_share, z_min_mm, z_max_mm]
    figures:
      - id: workspace
        number: null
        caption: null
        claims: []
        image: results/figures/workspace.png
        notes:
          - >-
            Our study, not the paper's. Sections of the constant-orientation workspace (every leg in its stroke) through
            the pose's position, coloured by the inverse condition number of the scaled line Jacobian; black nodes are
            singular, the red outline is the singularity-free component of the pose (determinant of one sign, flood
            fill on the grid). The recommended layout has its own stroke (results/design/recommended.yaml).
      - id: orientation_capability
        number: null
        caption: null
        claims: []
        image: results/figures/orientation_capability.png
        notes:
          - >-
            Per axis, the first rotation angle with a leg out of its stroke; the capability psi* is the minimum over
            the axes, an upper bound, with a certified lower bound from the stroke margins, the scan step and the
            axes' covering radius. Right: the orientation workspace's section phi_z = 0 in rotation-vector coordinates.
