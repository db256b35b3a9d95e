# Adversarial soundness tests (tests/test_adversarial.py): a Panda (a tree: two prismatic
# finger joints under the hand) on a base placed off the origin, turned and tilted.
name: adversarial_panda_offset_base
robot: panda
base: {xyz: [0.30, 0.20, 0.40], rpy: [0.20, 0.10, -0.80]}

obstacles:
  - {name: crate, box: {size: [0.25, 0.25, 0.25]}, xyz: [0.75, -0.15, 0.55], rpy: [0.0, 0.0, 0.5]}
  - {name: pole, cylinder: {radius: 0.04, length: 1.0}, xyz: [0.10, -0.35, 0.70]}
  - {name: ball, sphere: {radius: 0.10}, xyz: [0.55, 0.45, 0.95]}
  - {name: table, halfspace: {normal: [0, 0, 1], offset: 0.30}}
