# The UR10e cell of examples/robot: the nominal camera pose, the nominal tooltip and the
# hole all come from the robot model (pinocchio at the neutral configuration).
# Measurements: camtip simulate --out examples/robot --seed 5 (truth in truth.json).
robot_model:
  urdf: cell.urdf                            # relative to this file
  end_effector_frame: ur10e_d435_mount_link  # e: the frame of eMc and of the offsets
  camera_frame: ref_camera_link              # c: the frame cMo is expressed in
  camera_joint: ref_camera_joint             # fixed joint whose origin takes the camera correction
  tooltip_frame: ur10e_tooltip_link          # the nominal tooltip
  tooltip_joint: ur10e_tooltip_joint         # fixed joint whose origin takes the tooltip correction
  srdf: part.srdf                            # the hole: an HPP handle of the part
  handle: part/hole
  part_urdf: part.urdf                       # the pose of the handle's link in the part frame
prior_std:
  translation_m: 0.01
  rotation_rad: 0.035
localization_noise:
  translation_m: [0.003, 0.001, 0.001]
  rotation_rad: 0.0035
plan_poses:                                  # camtip plan --poses N: where the part is, how to enter the hole
  part_in_base:                              # nominal part pose in the URDF root (world), m
    translation_m: [0.7, 0.1, -0.4]
    quaternion_xyzw: [0.0, 0.0, 0.149438, 0.988771]   # 0.3 rad about z
  approach_in_part: [0, 0, -1]               # the tooltip enters the hole down the part's z
  max_tilt_deg: 25                           # largest angle between the tooltip axis and the approach
  start_configuration: [3.14159, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]   # first start of the IK
board_views:                                 # camtip plan --board-views N: where the chessboard is
  board_in_base:                             # rough pose of the board frame (first inner corner, z into the board)
    translation_m: [0.6, 0.1, 0.81]          # on the table, 1 cm above the robot's mounting plate (z 0.8)
    quaternion_xyzw: [1.0, 0.0, 0.0, 0.0]    # face up: its z points down into the table
  camera_intrinsics: camera.xml              # the D435 colour stream, 640 x 480
  optical_frame: camera_color_optical_frame  # the frame of the images
  start_configuration: [3.14159, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]
  image_margin_px: 70                        # covers 2.5 sigma of the mounting tolerance (2 deg, 1 cm: 26 px at 0.4 m)
  distance_range_m: [0.4, 0.7]
cell:                                        # what every stop and waypoint of a plan is checked against
  camera_intrinsics: camera_info.yaml        # the D435 colour stream: the part must be in its image
  optical_frame: camera_color_optical_frame  # the frame of that image in the URDF
  part_points: [[0.1075, 0.0, 1.32], [0.0575, -0.04, 1.3], [0.1575, 0.04, 1.3]]   # the hole and two points of the plate
  image_margin_px: 20
  depth_range_m: [0.15, 1.5]
  joint_limits:                              # the controller's, tighter than the URDF's +-2 pi
    shoulder_pan_joint: [-3.5, 3.5]
    wrist_3_joint: [-2.5, 2.5]
  obstacles:                                 # boxes in the robot base frame (the URDF root)
    - {name: wall, centre_m: [-0.6, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}
  max_joint_step_rad: 1.5
  standoff_m: 0.05
  part_radius_m: 0.2                         # the plate around the hole: the arm stays above it
