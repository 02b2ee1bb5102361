// Stub of geometry_msgs/msg/PointStamped (see ../../README.md).
#pragma once
#include <memory>
#include <string>

#include "rclcpp/rclcpp.hpp"

namespace std_msgs {
namespace msg {
struct Header {
    builtin_interfaces::msg::Time stamp;
    std::string frame_id;
};
} // namespace msg
} // namespace std_msgs

namespace geometry_msgs {
namespace msg {
struct Point {
    double x = 0.0, y = 0.0, z = 0.0;
};
struct PointStamped {
    std_msgs::msg::Header header;
    Point point;
    using SharedPtr = std::shared_ptr<PointStamped>;
};
} // namespace msg
} // namespace geometry_msgs
