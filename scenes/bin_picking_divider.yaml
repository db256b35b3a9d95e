# The bin-picking cell of bin_picking.yaml with a divider plate in the bin in front of the
# pick point: the case where the line of sight matters (dvc-pin binpick --occlusion,
# notebooks/04_occlusion.ipynb). From occluded_start to occluded_goal the straight move
# keeps the pick point in the frustum but passes behind the divider half-way.
# Format: see dvc_pin/scene.py. World frame = the robot's base frame (as in the paper).
name: bin_picking_divider
robot: irb6600
base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}

# The paper's camera: its frame coincides with the end-effector's (tool0), optical axis
# = +z of tool0. The 10 cm tool lies along that axis; its frame is at the tool's tip.
# Both are part of the robot: the camera's housing (an 8 x 8 x 5 cm box on the flange
# face) and the tool's shaft (a 3 cm-diameter cylinder from the flange to the tip) are
# collision geometry fixed to their frames (placements relative to the frame).
camera:
  name: camera
  parent: tool0
  xyz: [0, 0, 0]
  rpy: [0, 0, 0]
  geometry:
    - {name: housing, box: {size: [0.08, 0.08, 0.05]}, xyz: [0, 0, 0.025], color: [0.1, 0.1, 0.1, 1.0]}
  # The forearm's collision cylinder (radius 0.235 m up to 0.144 m past the wrist centre)
  # encloses the wrist fork the flange turns in, so the model's flange, housing and shaft
  # overlap it whenever the wrist bends (flange: the SRDF's link_4/link_6 pair; see
  # robots/irb6600/README.md). Their contact with link_4 is allowed, not checked.
  touch_links: [link_4]
tool:
  name: tool
  parent: camera
  xyz: [0, 0, 0.10]
  rpy: [0, 0, 0]
  geometry:
    - {name: shaft, cylinder: {radius: 0.015, length: 0.10}, xyz: [0, 0, -0.05], color: [0.7, 0.7, 0.7, 1.0]}
  touch_links: [link_4]

# The pick command (Scene.pick_pose) stops the tool's tip 2 cm above the target point,
# pointing down: the tool never touches what it picks, a gripper closes the gap.
pick: {approach: 0.02}

targets:
  pick: [1.80, 0.10, 0.15]          # a part on the bin's floor, 12 cm above its inside bottom

# Where the tool may be sampled (world frame): above and around the bin, down into it.
sampling_volume: {lower: [1.20, -0.75, 0.20], upper: [2.40, 0.75, 1.60]}

configurations:
  home: [0, 0, 0, 0, 0, 0]
  # tool0 1.5 m up above the bin centre, pointing down: sees "pick" near the image centre
  start: [0.00000, 0.30747, -0.04377, 0.00000, 1.30709, 0.00000]
  # tool 0.5 m above the pick point, pointing down
  approach: [0.05550, 0.57441, 0.28282, 0.00000, 0.71357, 0.05550]
  # the pick command solved by IK: the tool's tip pick.approach (2 cm) above the pick
  # point, tool0 12 cm above it, inside the bin
  pick: [0.05550, 0.90933, 0.25573, 0.00000, 0.40573, 0.05550]
  # (bin_picking's "corner" is left out: the forearm there meets the divider)
  # two views of the pick point past the divider's ends (camera 0.60 m from it, 53 deg up,
  # 26 deg to the robot's right; and 1.02 m, 39 deg up, 36 deg to its left): the target is
  # seen at both, and the straight move between them keeps it in the frustum all along,
  # but half-way the divider hides it
  occluded_start: [-0.08062, 0.40841, 0.77162, -1.03623, -0.36291, 0.93637]
  occluded_goal: [0.56933, 0.18985, 0.90439, -1.52252, 0.81494, 2.0862]

obstacles:
  - name: floor
    halfspace: {normal: [0, 0, 1], offset: 0}
    color: [0.8, 0.8, 0.8, 1.0]
  # a 1.0 m x 1.1 m x 0.5 m (inside) steel bin with 3 cm walls, x 1.27 m..2.33 m
  - name: bin
    bin: {inner_size: [1.00, 1.10, 0.50], wall_thickness: 0.03, floor: true}
    xyz: [1.80, 0.0, 0.0]
    color: [0.25, 0.45, 0.75, 1.0]
  # a divider plate standing on the bin's floor 30 cm in front of the pick point (on the
  # robot's side), 30 cm wide, 45 cm high (5 cm below the walls' top, so the forearm
  # reaching for the pick clears it): it hides the pick point from views straight from
  # the robot less than about 48 deg above the floor, not from views past its ends
  - name: divider
    box: {size: [0.02, 0.30, 0.45]}
    xyz: [1.50, 0.10, 0.255]
    color: [0.25, 0.45, 0.75, 1.0]
