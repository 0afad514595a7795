// Exceptions thrown by the core. ConfigError: a parameter outside its allowed range (the message
// names the parameter, its value and what is allowed). InstabilityError: the run produced a
// non-finite value or a density out of range (the message names the step and the cell).
#pragma once

#include <stdexcept>
#include <string>

namespace lbm {

class ConfigError : public std::invalid_argument {
public:
    explicit ConfigError(const std::string& what) : std::invalid_argument(what) {}
};

class InstabilityError : public std::runtime_error {
public:
    explicit InstabilityError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace lbm
