robot: irb6600
obstacles:
  - name: crate
    box: {size: [0.4, 0.3, 0.2]}
    xyz: [1.0, 0.5, 0.1]
    colour: [1, 0, 0, 1]
