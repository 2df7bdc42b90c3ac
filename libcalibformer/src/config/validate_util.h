#pragma once
/// @file Helpers that throw ConfigError naming the dotted field (private to config).
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>

#include "calibformer/core/error.h"
#include "calibformer/core/str.h"

namespace calibformer::config::detail {

/// `.inf` parses as a double: a bound from below alone would let it through.
inline void require_finite(const std::string& field, double value) {
  if (!std::isfinite(value)) {
    throw ConfigError(str(field, " = ", value, ", expected a finite number"));
  }
}

template <typename T>
void require_at_least(const std::string& field, T value, T min) {
  if constexpr (std::is_floating_point_v<T>) require_finite(field, value);
  if (!(value >= min)) throw ConfigError(str(field, " = ", value, ", expected >= ", min));
}

/// value in [min, max]: the upper bounds keep a hostile config (e.g. one embedded in a
/// checkpoint) from building a network of unbounded size.
template <typename T>
void require_in(const std::string& field, T value, T min, T max) {
  if (!(value >= min && value <= max)) {
    throw ConfigError(str(field, " = ", value, ", expected in [", min, ", ", max, "]"));
  }
}

inline void require_positive(const std::string& field, double value) {
  require_finite(field, value);
  if (!(value > 0)) throw ConfigError(str(field, " = ", value, ", expected > 0"));
}

inline void require_divisible(const std::string& field,
                              int64_t value,
                              int64_t divisor,
                              const std::string& what) {
  if (divisor <= 0 || value % divisor != 0) {
    throw ConfigError(
        str(field, " = ", value, ", expected a multiple of ", what, " (", divisor, ")"));
  }
}

}  // namespace calibformer::config::detail
