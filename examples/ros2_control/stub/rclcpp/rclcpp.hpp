// Stub of the rclcpp types the iivs plugin uses (declarations only; see ../README.md).
#pragma once
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace builtin_interfaces {
namespace msg {
struct Time {
    int32_t sec = 0;
    uint32_t nanosec = 0;
};
} // namespace msg
} // namespace builtin_interfaces

namespace rclcpp {
class Time {
public:
    Time(const builtin_interfaces::msg::Time &msg);
    double seconds() const;
};
class Duration {
public:
    double seconds() const;
};
class Logger {};
class QoS {};
class SystemDefaultsQoS : public QoS {};
class Parameter {
public:
    std::string as_string() const;
    std::vector<std::string> as_string_array() const;
};
template <typename MessageT> class Subscription {
public:
    using SharedPtr = std::shared_ptr<Subscription<MessageT>>;
};
} // namespace rclcpp

// The logging macros: printf-style, as rclcpp's.
#define RCLCPP_ERROR(logger, ...) ((void)(logger), std::fprintf(stderr, __VA_ARGS__))
#define RCLCPP_WARN(logger, ...) ((void)(logger), std::fprintf(stderr, __VA_ARGS__))
