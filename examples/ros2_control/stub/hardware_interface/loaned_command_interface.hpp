// Stub (declarations only; see ../README.md).
#pragma once
#include <string>
namespace hardware_interface {
class LoanedCommandInterface {
public:
    std::string get_name() const;
    bool set_value(double value);
    double get_value() const;
};
} // namespace hardware_interface
