# CALIBFORMER_BUILD_FUZZERS: every calibformer target is compiled with libFuzzer's coverage and
# the address + undefined-behaviour sanitizers, so a fuzz target sees (and ASan checks) the
# readers' own code. The fuzz executables link the fuzzer itself (fuzz/CMakeLists.txt).
# UB is fatal (-fno-sanitize-recover), otherwise UBSan prints and libFuzzer never notices.
if(CALIBFORMER_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "CALIBFORMER_BUILD_FUZZERS=ON needs clang (libFuzzer), got "
                        "${CMAKE_CXX_COMPILER_ID}: configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  # Any executable of this build (also tests or apps, when enabled) needs the sanitizer runtimes.
  add_link_options(-fsanitize=address,undefined)
endif()
