robot: irb6600
obstacles:
  - name: floor
    halfspace: {normal: [0, 0, 1]}
  - name: crate
    box: {}
    xyz: [1.0, 0.5, 0.1]
