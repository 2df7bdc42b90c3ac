#pragma once
/// @file Contract checks at the public functions of the torch-free modules (the role that
/// TORCH_CHECK plays in the torch modules): CALIBFORMER_CHECK(cond, parts...) throws
/// InvalidArgument with the parts streamed into its message.
#include <stdexcept>
#include <string>

#include "calibformer/core/str.h"

namespace calibformer {

/// A caller broke a function's documented contract (a bug, or input a boundary should have
/// refused). Not an Error: the command exits 1 for it, as for any other failure.
class InvalidArgument : public std::invalid_argument {
 public:
  explicit InvalidArgument(const std::string& message) : std::invalid_argument(message) {}
};

}  // namespace calibformer

#define CALIBFORMER_CHECK(cond, ...)                                                    \
  do {                                                                                  \
    if (!(cond)) throw ::calibformer::InvalidArgument(::calibformer::str(__VA_ARGS__)); \
  } while (false)
