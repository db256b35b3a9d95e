# Adversarial soundness tests (tests/test_adversarial.py): an IRB6600 whose base is placed
# off the world origin and turned, with a bin and a post within reach.
name: adversarial_irb6600_offset_base
robot: irb6600
base: {xyz: [-1.00, 0.50, 0.30], rpy: [0.0, 0.0, 0.70]}

camera: {name: camera, parent: tool0, xyz: [0.05, -0.08, 0.03], rpy: [0.3, -0.4, 1.2]}

obstacles:
  - name: bin
    bin: {inner_size: [0.80, 0.90, 0.45], wall_thickness: 0.04, floor: true}
    xyz: [0.38, 1.66, 0.30]
    rpy: [0.0, 0.0, 0.70]
  - {name: post, cylinder: {radius: 0.08, length: 2.0}, xyz: [-0.47, 1.73, 1.00]}
  - {name: beam, box: {size: [0.20, 1.50, 0.20]}, xyz: [0.30, 1.60, 2.00], rpy: [0.0, 0.0, 0.70]}
  - {name: floor, halfspace: {normal: [0, 0, 1], offset: 0.0}}
