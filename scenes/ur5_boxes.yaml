# A UR5 among three boxes: the benchmark scene of the collision check (issue 4), used
# over the whole joint range with self-collision on. Format: see dvc_pin/scene.py.
name: ur5_boxes
robot: ur5
base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}

configurations:
  home: [0, -1.5708, 0, -1.5708, 0, 0]

obstacles:
  - name: crate
    box: {size: [0.30, 0.30, 0.30]}
    xyz: [0.45, 0.30, 0.15]
    color: [0.7, 0.5, 0.3, 1.0]
  - name: pillar
    box: {size: [0.20, 0.30, 1.00]}
    xyz: [-0.30, -0.55, 0.50]
    color: [0.5, 0.5, 0.55, 1.0]
  - name: shelf
    box: {size: [0.40, 0.25, 0.05]}
    xyz: [0.35, -0.40, 0.60]
    color: [0.3, 0.6, 0.4, 1.0]
