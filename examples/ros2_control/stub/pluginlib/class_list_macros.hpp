// Stub of pluginlib's export macro (see ../README.md): checks the base class, registers nothing.
#pragma once
#include <type_traits>
#define PLUGINLIB_EXPORT_CLASS(Derived, Base) \
    static_assert(std::is_base_of<Base, Derived>::value, "a plugin derives from its base");
