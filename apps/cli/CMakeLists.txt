# The calibformer command. Without LibTorch (CALIBFORMER_WITH_TORCH=OFF) it has the geometric
# commands only: project, synth, perturbations, refine, convert, check.
set(_cli_sources main.cpp cmd_project.cpp cmd_synth.cpp cmd_perturbations.cpp cmd_refine.cpp
    cmd_convert.cpp cmd_check.cpp frame_input.cpp rig_runner.cpp)
if(CALIBFORMER_WITH_TORCH)
  list(APPEND _cli_sources cmd_model_info.cpp cmd_train.cpp cmd_eval.cpp cmd_tables.cpp
       cmd_calibrate.cpp cmd_export_model.cpp cmd_adapt.cpp shipped_models.cpp run_control.cpp)
endif()
add_executable(calibformer ${_cli_sources})
target_link_libraries(calibformer PRIVATE calibformer::calibformer CLI11::CLI11 Threads::Threads)
if(CALIBFORMER_WITH_TORCH)
  # Where shipped models and the adapt defaults are found when nothing else is named
  # (docs/models.md, docs/adapt.md): defined on the two sources that read them only, so that the
  # other objects do not depend on where the tree lies (ccache finds them for any clone).
  target_compile_definitions(calibformer PRIVATE CALIBFORMER_WITH_TORCH)
  set_source_files_properties(shipped_models.cpp cmd_adapt.cpp PROPERTIES COMPILE_DEFINITIONS
      "CALIBFORMER_SOURCE_MODELS_DIR=\"${PROJECT_SOURCE_DIR}/models\";CALIBFORMER_SOURCE_CONFIGS_DIR=\"${PROJECT_SOURCE_DIR}/configs\"")
  target_precompile_headers(calibformer PRIVATE <torch/types.h> <Eigen/Dense> <CLI/CLI.hpp>)
else()
  target_precompile_headers(calibformer PRIVATE <Eigen/Dense> <CLI/CLI.hpp>)
endif()
calibformer_set_warnings(calibformer)
set_target_properties(calibformer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
