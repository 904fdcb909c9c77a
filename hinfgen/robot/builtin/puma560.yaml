name: puma560
description: >-
  Unimation PUMA 560, standard DH. Rigid-body parameters only: no motor armature, no friction.
  Link 1 as published has zero mass and Iyy only (its principal moments violate the triangle
  inequality; hinfgen warns about it and uses it as published).
source: >-
  B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and inertial parameters of the
  PUMA 560 arm", IEEE ICRA 1986, pp. 510-518, as tabulated in P. Corke's Robotics Toolbox
  (mdl_puma560 / puma560.m, standard DH, kinematics from Paul and Zhang 1986). Torque limits are
  the peak joint torques commonly quoted for the arm. Drives: gear ratios from the same
  toolbox model (absolute values), 250-line encoders, DAC full scale = torque limit (assumed).
convention: standard_dh
gravity: [0.0, 0.0, -9.81]
links:
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 0.0
    com: [0.0, 0.0, 0.0]
    inertia: [[0.0, 0.0, 0.0], [0.0, 0.35, 0.0], [0.0, 0.0, 0.0]]
    limits: {position: [-2.7925, 2.7925], torque: 97.6}
    drive: {encoder_lines: 250, gear_ratio: 62.6111, torque_full_scale: 97.6}
  - joint: revolute
    alpha: 0.0
    a: 0.4318
    d: 0.0
    mass: 17.4
    com: [-0.3638, 0.006, 0.2275]
    inertia: [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]]
    limits: {position: [-0.7854, 3.9270], torque: 186.4}
    drive: {encoder_lines: 250, gear_ratio: 107.815, torque_full_scale: 186.4}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0203
    d: 0.15005
    mass: 4.8
    com: [-0.0203, -0.0141, 0.070]
    inertia: [[0.066, 0.0, 0.0], [0.0, 0.086, 0.0], [0.0, 0.0, 0.0125]]
    limits: {position: [-3.9270, 0.7854], torque: 89.4}
    drive: {encoder_lines: 250, gear_ratio: 53.7063, torque_full_scale: 89.4}
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.4318
    mass: 0.82
    com: [0.0, 0.019, 0.0]
    inertia: [[1.8e-3, 0.0, 0.0], [0.0, 1.3e-3, 0.0], [0.0, 0.0, 1.8e-3]]
    limits: {position: [-1.9199, 2.9671], torque: 24.2}
    drive: {encoder_lines: 250, gear_ratio: 76.0364, torque_full_scale: 24.2}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 0.34
    com: [0.0, 0.0, 0.0]
    inertia: [[0.3e-3, 0.0, 0.0], [0.0, 0.4e-3, 0.0], [0.0, 0.0, 0.3e-3]]
    limits: {position: [-1.7453, 1.7453], torque: 20.1}
    drive: {encoder_lines: 250, gear_ratio: 71.923, torque_full_scale: 20.1}
  - joint: revolute
    alpha: 0.0
    a: 0.0
    d: 0.0
    mass: 0.09
    com: [0.0, 0.0, 0.032]
    inertia: [[0.15e-3, 0.0, 0.0], [0.0, 0.15e-3, 0.0], [0.0, 0.0, 0.04e-3]]
    limits: {position: [-4.6426, 4.6426], torque: 21.3}
    drive: {encoder_lines: 250, gear_ratio: 76.686, torque_full_scale: 21.3}
