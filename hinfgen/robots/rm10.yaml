name: rm10
description: >-
  System Robot RM-10, the six-axis revolute industrial arm of the paper (section 5), with a
  spherical wrist, standard DH. ONLY THE LINK MASSES ARE PUBLISHED (the paper's Table 1).
  Everything else here is ASSUMED: a plausible anthropomorphic geometry for an arm of this size
  (shoulder offset 0.15 m, upper arm 0.60 m, forearm 0.65 m, flange 0.10 m; q = 0 is the home
  posture with the upper arm vertical and the forearm horizontal), centres of mass
  inside each link, inertias of solid boxes and cylinders with the published masses and those
  dimensions, torque limits and drive data (encoder lines, gear ratios, DAC full scale), and the
  joint friction and actuator dead zones, sized from each joint's torque limit L as the simulator's
  friction presets are: viscous 1 % of L per rad/s, Coulomb +1 % / -1.25 % of L (asymmetric),
  static 1.5 % of L with a Stribeck velocity of 0.02 rad/s, and an actuator dead zone of 1 % of L
  (dead zone + static = 2.5 % of L, near the 'coulomb' preset's 3 % static friction). The paper
  reports friction "in the actuators (a dead zone)" but no values; the rotor inertias are not known
  and are left out (no armature). Replace all of it with identified values before using the
  controller on the real arm.
source: >-
  Masses: paper Table 1 (38.65, 51.80, 84.10, 33.89, 7.36, 5.00 kg). Geometry, COMs, inertias,
  limits, drives and friction: assumed (see description).
assumed: [alpha, a, d, theta, com, inertia, limits, drive, friction]
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.15
    d: 0.45
    mass: 38.65
    com: [-0.10, 0.20, 0.0]
    inertia: [[0.89958, 0.0, 0.0], [0.0, 0.49472, 0.0], [0.0, 0.0, 0.89958]]
    limits: {position: [-2.97, 2.97], velocity: 2.5, torque: 400.0}
    drive: {encoder_lines: 4096, gear_ratio: 120.0, torque_full_scale: 500.0}
    friction: {viscous: 4, coulomb: [4, -5], static: 6, stribeck_velocity: 0.02, dead_zone: 4}
  - joint: revolute
    alpha: 0.0
    a: 0.60
    d: 0.0
    theta: -1.5707963267948966
    mass: 51.80
    com: [-0.30, 0.0, 0.05]
    inertia: [[0.28317, 0.0, 0.0], [0.0, 1.72667, 0.0], [0.0, 0.0, 1.66451]]
    limits: {position: [-2.27, 1.57], velocity: 2.5, torque: 600.0}
    drive: {encoder_lines: 4096, gear_ratio: 160.0, torque_full_scale: 800.0}
    friction: {viscous: 6, coulomb: [6, -7.5], static: 9, stribeck_velocity: 0.02, dead_zone: 6}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.12
    d: 0.0
    mass: 84.10
    com: [-0.06, 0.02, 0.0]
    inertia: [[0.87604, 0.0, 0.0], [0.0, 1.06877, 0.0], [0.0, 0.0, 1.06877]]
    limits: {position: [-2.36, 2.71], velocity: 2.5, torque: 350.0}
    drive: {encoder_lines: 4096, gear_ratio: 120.0, torque_full_scale: 450.0}
    friction: {viscous: 3.5, coulomb: [3.5, -4.375], static: 5.25, stribeck_velocity: 0.02, dead_zone: 3.5}
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.65
    mass: 33.89
    com: [0.0, -0.30, 0.0]
    inertia: [[1.24743, 0.0, 0.0], [0.0, 0.10845, 0.0], [0.0, 0.0, 1.24743]]
    limits: {position: [-3.49, 3.49], velocity: 4.0, torque: 90.0}
    drive: {encoder_lines: 2048, gear_ratio: 80.0, torque_full_scale: 120.0}
    friction: {viscous: 0.9, coulomb: [0.9, -1.125], static: 1.35, stribeck_velocity: 0.02, dead_zone: 0.9}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 7.36
    com: [0.0, 0.0, 0.02]
    inertia: [[0.01546, 0.0, 0.0], [0.0, 0.01546, 0.0], [0.0, 0.0, 0.01325]]
    limits: {position: [-2.09, 2.09], velocity: 4.0, torque: 60.0}
    drive: {encoder_lines: 2048, gear_ratio: 80.0, torque_full_scale: 80.0}
    friction: {viscous: 0.6, coulomb: [0.6, -0.75], static: 0.9, stribeck_velocity: 0.02, dead_zone: 0.6}
  - joint: revolute
    alpha: 0.0
    a: 0.0
    d: 0.10
    mass: 5.00
    com: [0.0, 0.0, -0.04]
    inertia: [[0.00579, 0.0, 0.0], [0.0, 0.00579, 0.0], [0.0, 0.0, 0.00625]]
    limits: {position: [-6.28, 6.28], velocity: 6.0, torque: 40.0}
    drive: {encoder_lines: 2048, gear_ratio: 60.0, torque_full_scale: 50.0}
    friction: {viscous: 0.4, coulomb: [0.4, -0.5], static: 0.6, stribeck_velocity: 0.02, dead_zone: 0.4}
