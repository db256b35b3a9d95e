name: nowhere
robot: irb9999
obstacles: []
