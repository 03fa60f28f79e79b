# The world shared by physics, camera, expert and the operator CLI. Frames: docs/frames.md.
# Values are the seed paper's (section 3) unless noted.
gravity_mps2: 9.81

marker:
  center_W: [2.2, 0.0, 0.8]     # floating marker board
  normal_W: [-1.0, 0.0, 0.0]    # printed face looks back toward the start area
  up_W: [0.0, 0.0, 1.0]
  dictionary: DICT_4X4_50
  id: 0
  side_m: 0.2                   # project choice; the paper does not state the marker size
  quiet_zone_m: 0.05            # white border on the board around the marker
  board_thickness_m: 0.01

bounds:                         # leaving this box ends the episode (out of bounds)
  min_W: [-3.5, -2.5, -0.5]
  max_W: [3.5, 2.5, 3.0]

task:
  target_W: [2.0, 0.0, 0.8]     # p*, 0.2 m in front of the marker
  initial_min_W: [-2.0, -1.0, 0.75]
  initial_max_W: [0.0, 1.0, 0.95]
