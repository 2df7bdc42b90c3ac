#pragma once
/// @file Runs a call that must throw exactly `E` and returns the message, for gmock matchers.
#include <exception>
#include <string>
#include <typeinfo>

#include <gtest/gtest.h>

namespace calibformer::testutil {

/// Returns what() of the `E` thrown by `f`; records a failure when `f` throws another type
/// (such as IoError instead of FormatError) or nothing.
template <typename E, typename F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected " << typeid(E).name() << ", got " << typeid(e).name() << ": "
                  << e.what();
    return {};
  }
  ADD_FAILURE() << "expected " << typeid(E).name() << ", nothing was thrown";
  return {};
}

}  // namespace calibformer::testutil
