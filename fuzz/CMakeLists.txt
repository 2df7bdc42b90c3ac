# libFuzzer targets: one executable per reader of a user's file. The target bodies
# (targets/) are shared with the replay test (tests/fuzz/replay_test.cpp); the library they
# call is instrumented by cmake/CalibformerFuzzing.cmake. Run them with `make fuzz`.
add_library(calibformer_fuzz_targets STATIC
    targets/target_util.cpp targets/calib_targets.cpp targets/data_targets.cpp
    targets/config_target.cpp)
target_include_directories(calibformer_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/targets)
target_link_libraries(calibformer_fuzz_targets PUBLIC calibformer::io calibformer::config)
calibformer_set_warnings(calibformer_fuzz_targets)

# calibformer_add_fuzzer(<name> [SOURCES <extra target sources>] [LIBS <targets>]): fuzz_<name>.
function(calibformer_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp ${ARG_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE calibformer_fuzz_targets ${ARG_LIBS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  calibformer_set_warnings(fuzz_${name})
  set_property(GLOBAL APPEND PROPERTY CALIBFORMER_FUZZERS fuzz_${name})
endfunction()

calibformer_add_fuzzer(odometry_calib)
calibformer_add_fuzzer(object_calib)
calibformer_add_fuzzer(raw_calib)
calibformer_add_fuzzer(velodyne)
calibformer_add_fuzzer(point_cloud)
calibformer_add_fuzzer(poses_times)
calibformer_add_fuzzer(perturbations)
calibformer_add_fuzzer(pose_json)
calibformer_add_fuzzer(config)
calibformer_add_fuzzer(image_header)
calibformer_add_fuzzer(camera_calib)
calibformer_add_fuzzer(rig)
set(_fuzz_extra)
if(CALIBFORMER_WITH_TORCH)
  calibformer_add_fuzzer(checkpoint SOURCES targets/checkpoint_target.cpp LIBS calibformer::model)
  # Writes a checkpoint-shaped seed (scripts/fuzz_seeds.sh runs it when it is built).
  add_executable(make_checkpoint_seed make_checkpoint_seed.cpp)
  target_link_libraries(make_checkpoint_seed PRIVATE calibformer::model)
  set_target_properties(make_checkpoint_seed PROPERTIES
      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  calibformer_set_warnings(make_checkpoint_seed)
  set(_fuzz_extra make_checkpoint_seed)
endif()

# `cmake --build build-fuzz --target fuzzers` builds them all (and only what they need).
get_property(_fuzzers GLOBAL PROPERTY CALIBFORMER_FUZZERS)
add_custom_target(fuzzers DEPENDS ${_fuzzers} ${_fuzz_extra})
