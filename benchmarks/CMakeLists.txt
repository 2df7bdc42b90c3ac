# Benchmark programs (CALIBFORMER_BUILD_BENCHMARKS). Each engineer adds a target here.

# --- model benchmark ---
add_executable(model_benchmark model_benchmark.cpp)
target_link_libraries(model_benchmark PRIVATE calibformer::calibformer)
target_precompile_headers(model_benchmark PRIVATE <torch/nn.h>)
calibformer_set_warnings(model_benchmark)

# --- projection benchmark ---
add_executable(projection_benchmark projection_benchmark.cpp)
target_link_libraries(projection_benchmark PRIVATE calibformer::dataset)
calibformer_set_warnings(projection_benchmark)

# --- synth benchmark ---
add_executable(synth_benchmark synth_benchmark.cpp)
target_link_libraries(synth_benchmark PRIVATE calibformer::synth benchmark::benchmark)
calibformer_set_warnings(synth_benchmark)

# --- loader benchmark ---
add_executable(loader_benchmark loader_benchmark.cpp)
target_link_libraries(loader_benchmark PRIVATE calibformer::train)
target_precompile_headers(loader_benchmark PRIVATE <torch/nn.h>)
calibformer_set_warnings(loader_benchmark)

# --- flow-solve noise study (docs/evaluation.md "Flow solve") ---
add_executable(flow_noise_study flow_noise_study.cpp)
target_link_libraries(flow_noise_study PRIVATE calibformer::dataset)
calibformer_set_warnings(flow_noise_study)

# --- refinement targets (docs/refine.md) ---
add_executable(refine_study refine_study.cpp)
target_link_libraries(refine_study PRIVATE calibformer::refine)
calibformer_set_warnings(refine_study)

add_executable(calibrate_study calibrate_study.cpp)
target_link_libraries(calibrate_study PRIVATE calibformer::calibrate)
calibformer_set_warnings(calibrate_study)
