# One obstacle of every kind (tests/test_scene.py).
name: every_kind
robot: irb6600
base: {xyz: [0.5, -0.25, 0.1], rpy: [0, 0, 0.5]}
camera: {name: eye, parent: tool0, xyz: [0, 0, 0.02]}
tool: {name: gripper, xyz: [0, 0, 0.15]}
targets:
  mark: [2.0, 0.0, 0.5]
sampling_volume: {lower: [1, -1, 0], upper: [2.5, 1, 2]}
configurations:
  zero: [0, 0, 0, 0, 0, 0]
obstacles:
  - name: floor
    halfspace: {normal: [0, 0, 2], offset: 0}
  - name: crate
    box: {size: [0.4, 0.3, 0.2]}
    xyz: [1.0, 0.5, 0.1]
    rpy: [0, 0, 0.3]
    color: [0.6, 0.4, 0.2, 1.0]
  - {name: pole, cylinder: {radius: 0.05, length: 1.0}, xyz: [0, 1.5, 0.5]}
  - {name: rail, capsule: {radius: 0.04, length: 0.8}, xyz: [0, -1.5, 0.5], rpy: [1.5708, 0, 0]}
  - {name: ball, sphere: {radius: 0.1}, xyz: [1.5, 1.0, 1.0]}
  - name: part
    mesh: {file: part.stl, scale: 2.0}
    xyz: [2.5, 0, 0]
  - name: part_surface
    mesh: {file: part.stl, scale: [1, 1, 0.5], as: bvh}
    xyz: [2.5, 1.0, 0]
  - name: tray
    bin: {inner_size: [0.6, 0.4, 0.2], wall_thickness: 0.02}
    xyz: [1.8, -1.0, 0]
  - name: frame
    bin: {inner_size: [0.6, 0.4, 0.2], wall_thickness: 0.02, floor: false}
    xyz: [1.8, 1.0, 0]
