// A ros2_control controller plugin running the iivs controller through its C ABI
// (capi/include/iivs.h): the cascade of Section IV of the paper (the I&I adaptive visual
// servo and the sliding-mode torque law) on two active joints of an arm.
//
// Claims the two joints' effort command interfaces and their position and velocity state
// interfaces; takes the image point from a geometry_msgs/PointStamped topic (point.x,
// point.y in image units, header.stamp the capture time on the controller manager's clock).
// The controller itself is built from a scenario TOML file, the one `iivs simulate` ran.
//
// NOT BUILT OR RUN WITH ROS 2 HERE: see ../README.md for what was and was not tested.
#pragma once

#include <array>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "controller_interface/controller_interface.hpp"
#include "geometry_msgs/msg/point_stamped.hpp"
#include "rclcpp/rclcpp.hpp"
#include "rclcpp_lifecycle/state.hpp"

#include "iivs.h"

namespace iivs_ros2_control {

class VisualServoController : public controller_interface::ControllerInterface {
public:
    VisualServoController() = default;
    ~VisualServoController() override;
    VisualServoController(const VisualServoController &) = delete;
    VisualServoController &operator=(const VisualServoController &) = delete;

    controller_interface::CallbackReturn on_init() override;
    controller_interface::InterfaceConfiguration command_interface_configuration() const override;
    controller_interface::InterfaceConfiguration state_interface_configuration() const override;
    controller_interface::CallbackReturn on_configure(const rclcpp_lifecycle::State &previous) override;
    controller_interface::CallbackReturn on_activate(const rclcpp_lifecycle::State &previous) override;
    controller_interface::CallbackReturn on_deactivate(const rclcpp_lifecycle::State &previous) override;
    controller_interface::return_type update(const rclcpp::Time &time,
                                             const rclcpp::Duration &period) override;

private:
    // The latest image point, handed from the subscription's thread to update()'s.
    struct LatestFrame {
        std::array<double, 2> y{{0.0, 0.0}};
        double stamp = 0.0;
        bool fresh = false;    // not yet given to the controller
        bool received = false; // any frame since configure
    };

    void on_point(const geometry_msgs::msg::PointStamped::SharedPtr msg);
    bool take_frame(IivsFrame &frame);
    void hold(double effort0, double effort1);

    std::vector<std::string> joints_;
    ::IivsController *ctrl_ = nullptr;
    bool started_ = false;
    std::mutex frame_mutex_;
    LatestFrame latest_;
    rclcpp::Subscription<geometry_msgs::msg::PointStamped>::SharedPtr subscription_;
};

} // namespace iivs_ros2_control
