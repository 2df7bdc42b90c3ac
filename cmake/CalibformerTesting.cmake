include(GoogleTest)
# calibformer_add_test(<name> LABEL <unit|integration|slow|gpu> SOURCES <files...> LIBS <targets...>)
# One executable per call; each test case runs as its own process under CTest.
function(calibformer_add_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} calibformer_testutil calibformer_test_main GTest::gmock)
  target_precompile_headers(${name} REUSE_FROM calibformer_testutil)
  calibformer_set_warnings(${name})
  gtest_discover_tests(${name}
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES LABELS ${ARG_LABEL}
      DISCOVERY_TIMEOUT 60)
endfunction()
