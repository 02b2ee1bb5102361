// Stub of rclcpp_lifecycle::LifecycleNode (declarations only; see ../README.md).
#pragma once
#include <functional>
#include <memory>
#include <string>

#include "rclcpp/rclcpp.hpp"
#include "rclcpp_lifecycle/state.hpp"

namespace rclcpp_lifecycle {
namespace node_interfaces {
class LifecycleNodeInterface {
public:
    enum class CallbackReturn { SUCCESS, FAILURE, ERROR };
};
} // namespace node_interfaces

class LifecycleNode {
public:
    rclcpp::Logger get_logger() const;
    rclcpp::Parameter get_parameter(const std::string &name) const;
    template <typename MessageT, typename CallbackT>
    typename rclcpp::Subscription<MessageT>::SharedPtr
    create_subscription(const std::string &topic, const rclcpp::QoS &qos, CallbackT &&callback);
};
} // namespace rclcpp_lifecycle
