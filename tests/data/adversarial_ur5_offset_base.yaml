# Adversarial soundness tests (tests/test_adversarial.py): a UR5 whose base is placed off
# the world origin, tilted and turned, among obstacles of every primitive kind.
name: adversarial_ur5_offset_base
robot: ur5
base: {xyz: [0.40, -0.30, 0.25], rpy: [0.25, -0.15, 1.10]}

configurations:
  home: [0, -1.5708, 0, -1.5708, 0, 0]

obstacles:
  - {name: crate, box: {size: [0.30, 0.25, 0.30]}, xyz: [0.95, 0.05, 0.40], rpy: [0.0, 0.0, 0.4]}
  - {name: pole, cylinder: {radius: 0.05, length: 1.20}, xyz: [0.05, 0.25, 0.60]}
  - {name: rail, capsule: {radius: 0.04, length: 0.80}, xyz: [0.55, -0.85, 0.75], rpy: [1.2, 0.0, 0.0]}
  - {name: ball, sphere: {radius: 0.12}, xyz: [0.10, -0.65, 0.95]}
  - {name: floor, halfspace: {normal: [0, 0, 1], offset: -0.45}}
