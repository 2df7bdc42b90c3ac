# Benchmark programs (CALIBFORMER_BUILD_BENCHMARKS). Each engineer adds a target here. Targets
# that link the network half (LibTorch) build only with CALIBFORMER_WITH_TORCH; the geometric
# studies build without it. benchmarks/README.md lists the studies.

if(NOT TARGET CLI11::CLI11)
  find_package(CLI11 REQUIRED)  # found at top level only when the apps are built
endif()

# --- synth benchmark ---
add_executable(synth_benchmark synth_benchmark.cpp)
target_link_libraries(synth_benchmark PRIVATE calibformer::synth benchmark::benchmark)
calibformer_set_warnings(synth_benchmark)

# --- refinement studies (docs/refine.md, docs/experiments/refine_*.md) ---
# The shared part: drives, trials, tables and the flags.
add_library(refine_study_common STATIC study/flags.cpp study/drive.cpp study/refine_trials.cpp)
target_include_directories(refine_study_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(refine_study_common PUBLIC calibformer::refine CLI11::CLI11)
calibformer_set_warnings(refine_study_common)

foreach(_study refine_targets refine_range refine_validity refine_basin_plot refine_edges
               lidar_scan_study refine_compensate refine_features_timing)
  add_executable(${_study} ${_study}.cpp)
  target_link_libraries(${_study} PRIVATE refine_study_common)
  calibformer_set_warnings(${_study})
endforeach()

if(CALIBFORMER_WITH_TORCH)
  # --- model benchmark ---
  add_executable(model_benchmark model_benchmark.cpp)
  target_link_libraries(model_benchmark PRIVATE calibformer::calibformer)
  target_precompile_headers(model_benchmark REUSE_FROM calibformer_model)
  calibformer_set_warnings(model_benchmark)

  # --- projection benchmark ---
  add_executable(projection_benchmark projection_benchmark.cpp)
  target_link_libraries(projection_benchmark PRIVATE calibformer::dataset)
  calibformer_set_warnings(projection_benchmark)

  # --- loader benchmark ---
  add_executable(loader_benchmark loader_benchmark.cpp)
  target_link_libraries(loader_benchmark PRIVATE calibformer::train)
  target_precompile_headers(loader_benchmark REUSE_FROM calibformer_model)
  calibformer_set_warnings(loader_benchmark)

  # --- flow-solve noise study (docs/evaluation.md "Flow solve") ---
  add_executable(flow_noise_study flow_noise_study.cpp)
  target_link_libraries(flow_noise_study PRIVATE calibformer::dataset)
  calibformer_set_warnings(flow_noise_study)

  # --- the calibrate pipeline study (docs/experiments/calibrate_pipeline.md) ---
  add_executable(calibrate_study calibrate_study.cpp)
  target_link_libraries(calibrate_study PRIVATE calibformer::calibrate CLI11::CLI11)
  calibformer_set_warnings(calibrate_study)
endif()
