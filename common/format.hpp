// Numbers in messages and keys, formatted one way for every tool.
#pragma once
#include <string>

namespace vc {

/// One number in printf format `f` (a single conversion of a double): fmt("%.3g", x).
std::string fmt(const char* f, double v);

/// A number with `digits` significant digits as an ostream prints it (1e-05, 0.25, 1234).
std::string num(double v, int digits = 4);

}  // namespace vc
