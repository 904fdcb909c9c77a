name: kuka7
description: >-
  ILLUSTRATIVE 7-DOF arm shaped like a KUKA LBR iiwa 14 R820 (modified DH, Craig): shoulder at
  0.36 m, upper arm 0.42 m, forearm 0.40 m, spherical wrist, every joint axis perpendicular to the
  next. The masses and inertias are plausible round figures for an arm of this size (4.0, 4.0,
  3.0, 2.7, 1.7, 1.8, 0.3 kg; inertias about the COM in the link frames, chosen to satisfy the
  triangle inequality), NOT identified parameters of any real robot. It is here to benchmark a
  7-joint chain; do not control a real arm with it.
source: >-
  Kinematics: the published link lengths of the LBR iiwa 14 R820 (0.36, 0.42, 0.40 m). Limits:
  the published axis ranges (+-170, 120, 170, 120, 170, 120, 175 deg), speeds and torques of that
  arm. Masses, centres of mass and inertias: assumed, illustrative.
assumed: [com, inertia, mass]
convention: modified_dh
gravity: [0.0, 0.0, -9.81]
links:
  - joint: revolute
    alpha: 0.0
    a: 0.0
    d: 0.36
    mass: 4.0
    com: [0.0, -0.03, -0.12]
    inertia: [[0.1, 0.0, 0.0], [0.0, 0.09, 0.0], [0.0, 0.0, 0.02]]
    limits: {position: [-2.967, 2.967], velocity: 1.483, torque: 320.0}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 4.0
    com: [0.0, -0.06, 0.03]
    inertia: [[0.05, 0.0, 0.0], [0.0, 0.018, 0.0], [0.0, 0.0, 0.044]]
    limits: {position: [-2.094, 2.094], velocity: 1.483, torque: 320.0}
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.42
    mass: 3.0
    com: [0.0, 0.03, -0.13]
    inertia: [[0.08, 0.0, 0.0], [0.0, 0.075, 0.0], [0.0, 0.0, 0.01]]
    limits: {position: [-2.967, 2.967], velocity: 1.745, torque: 176.0}
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 2.7
    com: [0.0, 0.067, 0.034]
    inertia: [[0.03, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.029]]
    limits: {position: [-2.094, 2.094], velocity: 1.309, torque: 176.0}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0
    d: 0.40
    mass: 1.7
    com: [0.0, 0.02, -0.16]
    inertia: [[0.02, 0.0, 0.0], [0.0, 0.018, 0.0], [0.0, 0.0, 0.005]]
    limits: {position: [-2.967, 2.967], velocity: 2.269, torque: 110.0}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 1.8
    com: [0.0, -0.004, 0.001]
    inertia: [[0.005, 0.0, 0.0], [0.0, 0.0036, 0.0], [0.0, 0.0, 0.0047]]
    limits: {position: [-2.094, 2.094], velocity: 2.356, torque: 40.0}
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 0.3
    com: [0.0, 0.0, 0.07]
    inertia: [[0.001, 0.0, 0.0], [0.0, 0.001, 0.0], [0.0, 0.0, 0.001]]
    limits: {position: [-3.054, 3.054], velocity: 2.356, torque: 40.0}
