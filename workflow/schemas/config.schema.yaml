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
        description: label of a custom geometry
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
  claims:
    type: object
    additionalProperties: false
    default: {}
    properties:
      registry:
        type: string
        default: config/claims.yaml
        description: claims registry with the paper's values (paper values only)
