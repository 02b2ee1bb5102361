// Stub (declarations only; see ../README.md).
#pragma once
#include <string>
namespace hardware_interface {
class LoanedStateInterface {
public:
    std::string get_name() const;
    double get_value() const;
};
} // namespace hardware_interface
