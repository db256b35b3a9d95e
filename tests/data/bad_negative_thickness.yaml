robot: irb6600
obstacles:
  - name: bin
    bin: {inner_size: [1.0, 0.8, 0.5], wall_thickness: -0.03}
    xyz: [1.8, 0, 0]
