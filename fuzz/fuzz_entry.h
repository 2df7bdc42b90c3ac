#pragma once
/// @file The libFuzzer side of a fuzz target: an UnexpectedException (or any exception from the
/// harness itself) is printed and trapped, so libFuzzer reports the input as a crash.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>

#include "targets/fuzz_targets.h"

namespace calibformer::fuzz {

inline int run_or_trap(void (*target)(const uint8_t*, size_t), const uint8_t* data, size_t size) {
  try {
    target(data, size);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibformer fuzz: %s\n", e.what());
    __builtin_trap();
  } catch (...) {
    std::fprintf(stderr, "calibformer fuzz: a non-std::exception escaped the target\n");
    __builtin_trap();
  }
  return 0;
}

}  // namespace calibformer::fuzz
