name: planar2
description: >-
  Two-link planar arm moving in a vertical plane (joint axes horizontal, gravity along -y of
  the base frame). Uniform slender links with the centre of mass at mid-link and I = m l^2 / 12.
source: docs/theory.md §5 test arm (m = 2, 1 kg; l = 0.5, 0.4 m)
convention: standard_dh
gravity: [0.0, -9.81, 0.0]
links:
  - joint: revolute
    alpha: 0.0
    a: 0.5
    d: 0.0
    mass: 2.0
    com: [-0.25, 0.0, 0.0]
    inertia: [[0.0, 0.0, 0.0], [0.0, 0.041666666666666664, 0.0], [0.0, 0.0, 0.041666666666666664]]
    limits: {position: [-3.14, 3.14], velocity: 6.0, torque: 60.0}
  - joint: revolute
    alpha: 0.0
    a: 0.4
    d: 0.0
    mass: 1.0
    com: [-0.2, 0.0, 0.0]
    inertia: [[0.0, 0.0, 0.0], [0.0, 0.013333333333333334, 0.0], [0.0, 0.0, 0.013333333333333334]]
    limits: {position: [-3.14, 3.14], velocity: 6.0, torque: 30.0}
