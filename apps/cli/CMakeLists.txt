add_executable(calibformer main.cpp cmd_project.cpp cmd_synth.cpp cmd_model_info.cpp cmd_train.cpp
    cmd_eval.cpp cmd_perturbations.cpp cmd_tables.cpp cmd_refine.cpp cmd_calibrate.cpp
    frame_input.cpp)
target_link_libraries(calibformer PRIVATE calibformer::calibformer CLI11::CLI11)
target_precompile_headers(calibformer PRIVATE <torch/types.h> <Eigen/Dense> <CLI/CLI.hpp>)
calibformer_set_warnings(calibformer)
set_target_properties(calibformer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
