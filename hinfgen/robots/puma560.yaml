name: puma560
description: >-
  Unimation PUMA 560, standard DH, with its drives as Corke's toolbox models them: motor rotor
  inertia Jm (armature Jm G^2 on the diagonal of M), viscous friction B G^2 and asymmetric Coulomb
  friction Tc |G|, all reflected from the motor to the link side. No static friction or dead zone
  is published (the plant simulation uses Karnopp stiction at the Coulomb level). Link 1 as published has zero mass and Iyy only (its principal moments violate the triangle
  inequality; hinfgen warns about it and uses it as published).
source: >-
  B. Armstrong, O. Khatib, J. Burdick, "The explicit dynamic model and inertial parameters of the
  PUMA 560 arm", IEEE ICRA 1986, pp. 510-518, as tabulated in P. Corke's Robotics Toolbox
  (mdl_puma560 / puma560.m, standard DH, kinematics from Paul and Zhang 1986). Torque limits are
  the peak joint torques commonly quoted for the arm. Drives: motor inertia Jm, gear ratio G,
  viscous B and Coulomb Tc (motor side) from the same toolbox model, petercorke/robotics-toolbox-matlab
  mdl_puma560.m ("params of 8/95", Corke and Armstrong-Helouvry, "A search for consensus among
  model parameters reported for the PUMA 560 robot", IEEE ICRA 1994); hinfgen takes |G| (the sign
  is the motor's wiring direction and changes neither M nor the friction). 250-line encoders and
  DAC full scale = torque limit are assumed.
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
    drive: {encoder_lines: 250, gear_ratio: 62.6111, rotor_inertia: 200.0e-6, torque_full_scale: 97.6}
    # B = 1.48e-3, Tc = [0.395, -0.435] (motor side): viscous B G^2, coulomb Tc |G|
    friction: {viscous: 5.80182, coulomb: [24.7314, -27.2358]}
  - joint: revolute
    alpha: 0.0
    a: 0.4318
    d: 0.0
    mass: 17.4
    com: [-0.3638, 0.006, 0.2275]
    inertia: [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]]
    limits: {position: [-0.7854, 3.9270], torque: 186.4}
    drive: {encoder_lines: 250, gear_ratio: 107.815, rotor_inertia: 200.0e-6, torque_full_scale: 186.4}
    # B = 0.817e-3, Tc = [0.126, -0.071] (motor side): viscous B G^2, coulomb Tc |G|
    friction: {viscous: 9.49687, coulomb: [13.5847, -7.65486]}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0203
    d: 0.15005
    mass: 4.8
    com: [-0.0203, -0.0141, 0.070]
    inertia: [[0.066, 0.0, 0.0], [0.0, 0.086, 0.0], [0.0, 0.0, 0.0125]]
    limits: {position: [-3.9270, 0.7854], torque: 89.4}
    drive: {encoder_lines: 250, gear_ratio: 53.7063, rotor_inertia: 200.0e-6, torque_full_scale: 89.4}
    # B = 1.38e-3, Tc = [0.132, -0.105] (motor side): viscous B G^2, coulomb Tc |G|
    friction: {viscous: 3.98043, coulomb: [7.08923, -5.63916]}
  - joint: revolute
    alpha: 1.5707963267948966
    a: 0.0
    d: 0.4318
    mass: 0.82
    com: [0.0, 0.019, 0.0]
    inertia: [[1.8e-3, 0.0, 0.0], [0.0, 1.3e-3, 0.0], [0.0, 0.0, 1.8e-3]]
    limits: {position: [-1.9199, 2.9671], torque: 24.2}
    drive: {encoder_lines: 250, gear_ratio: 76.0364, rotor_inertia: 33.0e-6, torque_full_scale: 24.2}
    # B = 71.2e-6, Tc = [11.2e-3, -16.9e-3] (motor side): viscous B G^2, coulomb Tc |G|
    friction: {viscous: 0.411645, coulomb: [0.851608, -1.28502]}
  - joint: revolute
    alpha: -1.5707963267948966
    a: 0.0
    d: 0.0
    mass: 0.34
    com: [0.0, 0.0, 0.0]
    inertia: [[0.3e-3, 0.0, 0.0], [0.0, 0.4e-3, 0.0], [0.0, 0.0, 0.3e-3]]
    limits: {position: [-1.7453, 1.7453], torque: 20.1}
    drive: {encoder_lines: 250, gear_ratio: 71.923, rotor_inertia: 33.0e-6, torque_full_scale: 20.1}
    # B = 82.6e-6, Tc = [9.26e-3, -14.5e-3] (motor side): viscous B G^2, coulomb Tc |G|
    friction: {viscous: 0.427283, coulomb: [0.666007, -1.04288]}
  - joint: revolute
    alpha: 0.0
    a: 0.0
    d: 0.0
    mass: 0.09
    com: [0.0, 0.0, 0.032]
    inertia: [[0.15e-3, 0.0, 0.0], [0.0, 0.15e-3, 0.0], [0.0, 0.0, 0.04e-3]]
    limits: {position: [-4.6426, 4.6426], torque: 21.3}
    drive: {encoder_lines: 250, gear_ratio: 76.686, rotor_inertia: 33.0e-6, torque_full_scale: 21.3}
    # B = 36.7e-6, Tc = [3.96e-3, -10.5e-3] (motor side): viscous B G^2, coulomb Tc |G|
    friction: {viscous: 0.215823, coulomb: [0.303677, -0.805203]}
