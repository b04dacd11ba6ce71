# The RealSense D435 colour stream of the UR10e pointing cell (its published camera_info,
# distortion not recorded), as ROS camera_calibration writes it.
image_width: 640
image_height: 480
camera_name: camera_color
camera_matrix: {rows: 3, cols: 3, data: [606.6, 0.0, 320.6, 0.0, 605.5, 243.5, 0.0, 0.0, 1.0]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0.0, 0.0, 0.0, 0.0, 0.0]}
