// The ros2_control plugin of iivs_controller.hpp. Every call into iivs goes through the C ABI;
// update() allocates nothing (iivs_controller_update makes no allocation, the frame hand-off
// is a try_lock on a mutex the subscription holds for a few copies).
//
// NOT BUILT OR RUN WITH ROS 2 HERE: .ci/run compiles this file against stub headers of the
// ROS 2 types (../stub/), which checks it against the C header, not against ROS 2 itself.
#include "iivs_ros2_control/iivs_controller.hpp"

#include <functional>

#include "hardware_interface/types/hardware_interface_type_values.hpp"
#include "pluginlib/class_list_macros.hpp"

namespace iivs_ros2_control {

using controller_interface::CallbackReturn;
using controller_interface::interface_configuration_type;
using controller_interface::InterfaceConfiguration;
using controller_interface::return_type;

VisualServoController::~VisualServoController() { iivs_controller_free(ctrl_); }

CallbackReturn VisualServoController::on_init() {
    // joints: the two active joints, root first, as in the scenario's robot.active_joints.
    auto_declare<std::vector<std::string>>("joints", std::vector<std::string>());
    // scenario_file: the scenario TOML `iivs simulate` ran (robot, camera guess, curve, gains).
    auto_declare<std::string>("scenario_file", std::string());
    // image_topic: geometry_msgs/PointStamped, point.x/.y the tracked point in the image.
    auto_declare<std::string>("image_topic", std::string("/iivs/image_point"));
    return CallbackReturn::SUCCESS;
}

InterfaceConfiguration VisualServoController::command_interface_configuration() const {
    InterfaceConfiguration config{interface_configuration_type::INDIVIDUAL, {}};
    for (const auto &joint : joints_)
        config.names.push_back(joint + "/" + hardware_interface::HW_IF_EFFORT);
    return config;
}

InterfaceConfiguration VisualServoController::state_interface_configuration() const {
    // Ordered: position of both joints, then velocity of both (update() reads them so).
    InterfaceConfiguration config{interface_configuration_type::INDIVIDUAL, {}};
    for (const auto &joint : joints_)
        config.names.push_back(joint + "/" + hardware_interface::HW_IF_POSITION);
    for (const auto &joint : joints_)
        config.names.push_back(joint + "/" + hardware_interface::HW_IF_VELOCITY);
    return config;
}

CallbackReturn VisualServoController::on_configure(const rclcpp_lifecycle::State &) {
    auto node = get_node();
    joints_ = node->get_parameter("joints").as_string_array();
    if (joints_.size() != 2) {
        RCLCPP_ERROR(node->get_logger(), "'joints' must name the two active joints, root first");
        return CallbackReturn::FAILURE;
    }
    const std::string scenario = node->get_parameter("scenario_file").as_string();
    char message[1024];
    iivs_controller_free(ctrl_);
    ctrl_ = nullptr;
    if (iivs_controller_from_scenario_file(scenario.c_str(), &ctrl_, message, sizeof message) !=
        IIVS_STATUS_OK) {
        RCLCPP_ERROR(node->get_logger(), "iivs: %s", message);
        return CallbackReturn::FAILURE;
    }
    {
        std::lock_guard<std::mutex> lock(frame_mutex_);
        latest_ = LatestFrame{};
    }
    subscription_ = node->create_subscription<geometry_msgs::msg::PointStamped>(
        node->get_parameter("image_topic").as_string(), rclcpp::SystemDefaultsQoS(),
        std::bind(&VisualServoController::on_point, this, std::placeholders::_1));
    return CallbackReturn::SUCCESS;
}

void VisualServoController::on_point(const geometry_msgs::msg::PointStamped::SharedPtr msg) {
    std::lock_guard<std::mutex> lock(frame_mutex_);
    latest_.y = {{msg->point.x, msg->point.y}};
    latest_.stamp = rclcpp::Time(msg->header.stamp).seconds();
    latest_.fresh = true;
    latest_.received = true;
}

// The newest frame not yet given to the controller, if the subscription is not writing one.
bool VisualServoController::take_frame(IivsFrame &frame) {
    std::unique_lock<std::mutex> lock(frame_mutex_, std::try_to_lock);
    if (!lock.owns_lock() || !latest_.fresh) return false;
    frame.y[0] = latest_.y[0];
    frame.y[1] = latest_.y[1];
    frame.stamp = latest_.stamp;
    latest_.fresh = false;
    return true;
}

CallbackReturn VisualServoController::on_activate(const rclcpp_lifecycle::State &) {
    // reset() needs a first image: refuse to start blind.
    std::lock_guard<std::mutex> lock(frame_mutex_);
    if (!latest_.received) {
        RCLCPP_ERROR(get_node()->get_logger(), "no image point on the topic yet: start the camera first");
        return CallbackReturn::FAILURE;
    }
    latest_.fresh = true; // the first update resets with the newest frame
    started_ = false;
    return CallbackReturn::SUCCESS;
}

CallbackReturn VisualServoController::on_deactivate(const rclcpp_lifecycle::State &) {
    hold(0.0, 0.0);
    return CallbackReturn::SUCCESS;
}

void VisualServoController::hold(double effort0, double effort1) {
    if (command_interfaces_.size() == 2) {
        command_interfaces_[0].set_value(effort0);
        command_interfaces_[1].set_value(effort1);
    }
}

return_type VisualServoController::update(const rclcpp::Time &time, const rclcpp::Duration &) {
    const double q[2] = {state_interfaces_[0].get_value(), state_interfaces_[1].get_value()};
    const double qdot[2] = {state_interfaces_[2].get_value(), state_interfaces_[3].get_value()};
    IivsFrame frame;
    IivsMeasurement m = {time.seconds(), q, 2, qdot, 2, nullptr};
    if (take_frame(frame)) m.frame = &frame;
    if (!started_) {
        if (m.frame == nullptr) return return_type::OK; // the frame is being written: next tick
        if (iivs_controller_reset(ctrl_, &m) != IIVS_STATUS_OK) {
            RCLCPP_ERROR(get_node()->get_logger(), "iivs reset: %s", iivs_controller_last_error(ctrl_));
            return return_type::ERROR;
        }
        started_ = true;
    }
    IivsCommand command;
    if (iivs_controller_update(ctrl_, &m, &command) != IIVS_STATUS_OK) {
        RCLCPP_ERROR(get_node()->get_logger(), "iivs update: %s", iivs_controller_last_error(ctrl_));
        hold(0.0, 0.0);
        return return_type::ERROR;
    }
    if (command.kind != IIVS_COMMAND_KIND_TORQUE) {
        RCLCPP_ERROR(get_node()->get_logger(),
                     "the scenario's controller commands joint velocities: this plugin claims efforts");
        return return_type::ERROR;
    }
    hold(command.value[0], command.value[1]);
    return return_type::OK;
}

} // namespace iivs_ros2_control

PLUGINLIB_EXPORT_CLASS(iivs_ros2_control::VisualServoController,
                       controller_interface::ControllerInterface)
