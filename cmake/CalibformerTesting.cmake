include(GoogleTest)
# The timeout of one test case of a label, in seconds, for a 2-core machine running two tests at
# once: a unit test takes under 5 s (unit tests are what `make test-fast` runs), an integration
# test under 70 s, a slow one a few minutes. A test that needs longer says so (TIMEOUT).
function(calibformer_label_timeout label out)
  if(label STREQUAL "unit")
    set(${out} 60 PARENT_SCOPE)
  elseif(label STREQUAL "slow")
    set(${out} 1200 PARENT_SCOPE)
  else()
    set(${out} 300 PARENT_SCOPE)
  endif()
endfunction()

# calibformer_add_test(<name> [LABEL <unit|integration|slow|gpu>] [TORCH] [TIMEOUT <s>]
#                      SOURCES <files...> LIBS <targets...>)
# One executable per call; each test case runs as its own process under CTest. TORCH: the test
# uses LibTorch (its main applies the command's oneDNN setting; its label gets the suffix
# _torch); without it the test builds in the torch-free configuration too.
function(calibformer_add_test name)
  cmake_parse_arguments(ARG "TORCH" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  if(NOT ARG_TIMEOUT)
    calibformer_label_timeout(${ARG_LABEL} ARG_TIMEOUT)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  if(ARG_TORCH)
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} calibformer_testutil_torch
        calibformer_test_main_torch GTest::gmock)
    target_precompile_headers(${name} REUSE_FROM calibformer_testutil_torch)
  else()
    target_link_libraries(${name} PRIVATE ${ARG_LIBS} calibformer_testutil calibformer_test_main
        GTest::gmock)
    target_precompile_headers(${name} REUSE_FROM calibformer_testutil)
  endif()
  calibformer_set_warnings(${name})
  # One label a test (gtest_discover_tests cannot pass a list): a LibTorch test's carries the
  # suffix _torch, so `ctest -L torch` selects them and `-L unit`, `-LE gpu` still match.
  set(_label ${ARG_LABEL})
  if(ARG_TORCH)
    set(_label ${ARG_LABEL}_torch)
  endif()
  gtest_discover_tests(${name}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES LABELS ${_label} TIMEOUT ${ARG_TIMEOUT}
      DISCOVERY_TIMEOUT 60)
endfunction()
