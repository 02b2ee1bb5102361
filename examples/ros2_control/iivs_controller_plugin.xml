<library path="iivs_ros2_control">
  <class name="iivs_ros2_control/VisualServoController"
         type="iivs_ros2_control::VisualServoController"
         base_class_type="controller_interface::ControllerInterface">
    <description>The iivs cascade (I&amp;I adaptive visual servo, sliding-mode torques) on two joints, through the iivs C ABI.</description>
  </class>
</library>
