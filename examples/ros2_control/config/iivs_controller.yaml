# An example controller_manager configuration for the UR5's shoulder and elbow (the joints of
# scenarios/ur5_planar.toml). Untested with ROS 2 (see ../README.md).
controller_manager:
  ros__parameters:
    update_rate: 1000  # Hz: the scenario's period must match (the implicit law checks it)
    iivs_controller:
      type: iivs_ros2_control/VisualServoController

iivs_controller:
  ros__parameters:
    joints: [shoulder_lift_joint, elbow_joint]
    scenario_file: /path/to/iivs/scenarios/ur5_planar.toml
    image_topic: /iivs/image_point
