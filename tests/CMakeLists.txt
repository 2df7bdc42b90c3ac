# Test helpers shared by every test executable (namespace calibformer::testutil). The torch-free
# ones serve the geometric core's tests, which build without LibTorch.
add_library(calibformer_testutil STATIC testutil/temp_files.cpp testutil/processes.cpp)
target_include_directories(calibformer_testutil PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calibformer_testutil PUBLIC calibformer::io GTest::gmock GTest::gtest)
# The folders a test reads are compiled into one source file only, so that the other test objects
# do not depend on where the tree lies (ccache finds them for any clone).
set_source_files_properties(testutil/temp_files.cpp PROPERTIES COMPILE_DEFINITIONS
    "CALIBFORMER_SHARED_DIR=\"${CALIBFORMER_SHARED_DIR}\";CALIBFORMER_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";CALIBFORMER_BUILD_DIR=\"${PROJECT_BINARY_DIR}\"")
# Every test target takes this precompiled header, or the LibTorch one below, with REUSE_FROM
# (cmake/CalibformerTesting.cmake): a copy of its own would cost each target 150-400 MB.
target_precompile_headers(calibformer_testutil PRIVATE
    <Eigen/Dense> <gtest/gtest.h> <gmock/gmock.h>)
calibformer_set_warnings(calibformer_testutil)
# Synthetic and real drives prepared for the refinement (the refine and calibrate tests).
add_library(calibformer_testutil_drive STATIC testutil/refine_drive.cpp)
target_link_libraries(calibformer_testutil_drive PUBLIC calibformer_testutil calibformer::refine
    calibformer::synth)
target_precompile_headers(calibformer_testutil_drive REUSE_FROM calibformer_testutil)
calibformer_set_warnings(calibformer_testutil_drive)
# main() of every test executable (testutil/test_main.cpp: the command's process settings).
add_library(calibformer_test_main OBJECT testutil/test_main.cpp)
target_link_libraries(calibformer_test_main PUBLIC calibformer_testutil)
target_precompile_headers(calibformer_test_main REUSE_FROM calibformer_testutil)
calibformer_set_warnings(calibformer_test_main)
if(CALIBFORMER_WITH_TORCH)
  add_library(calibformer_testutil_torch STATIC testutil/kitti_tree.cpp)
  target_link_libraries(calibformer_testutil_torch PUBLIC calibformer_testutil calibformer::dataset)
  target_precompile_headers(calibformer_testutil_torch PRIVATE
      <torch/types.h> <Eigen/Dense> <gtest/gtest.h> <gmock/gmock.h>)
  calibformer_set_warnings(calibformer_testutil_torch)
  add_library(calibformer_test_main_torch OBJECT testutil/test_main.cpp)
  target_link_libraries(calibformer_test_main_torch PUBLIC calibformer_testutil_torch)
  target_compile_definitions(calibformer_test_main_torch PRIVATE CALIBFORMER_TEST_WITH_TORCH)
  target_precompile_headers(calibformer_test_main_torch REUSE_FROM calibformer_testutil_torch)
  calibformer_set_warnings(calibformer_test_main_torch)
endif()

# ---- the geometric core (torch-free) ----
calibformer_add_test(core_tests SOURCES core/keyed_rng_test.cpp core/file_util_test.cpp
    core/progress_test.cpp core/order_stats_test.cpp core/temp_files_test.cpp
    core/sha256_test.cpp core/parallel_test.cpp
    LIBS calibformer::core)
calibformer_add_test(camera_tests SOURCES camera/camera_test.cpp
    LIBS calibformer::camera Ceres::ceres calibformer_opencv_calib)
calibformer_add_test(geometry_tests
    SOURCES geometry/pose_test.cpp geometry/perturbation_test.cpp geometry/pose_error_test.cpp
    LIBS calibformer::geometry)
calibformer_add_test(io_tests
    SOURCES io/velodyne_io_test.cpp io/image_io_test.cpp io/kitti_calib_test.cpp
            io/calib_writer_test.cpp io/kitti_sequence_test.cpp io/hostile_input_test.cpp
            io/camera_calib_test.cpp io/rig_test.cpp io/pinhole_view_test.cpp
            io/point_cloud_file_test.cpp
    LIBS calibformer::io calibformer::config)
calibformer_add_test(config_tests SOURCES config/config_test.cpp config/coverage_test.cpp
    LIBS calibformer::config)
calibformer_add_test(synth_tests
    SOURCES synth/bvh_test.cpp synth/kitti_rig_test.cpp synth/synth_config_test.cpp
            synth/sensor_sim_test.cpp synth/randomise_test.cpp
    LIBS calibformer::synth)
calibformer_add_test(synth_integration_tests LABEL integration
    SOURCES synth/dataset_writer_test.cpp synth/consistency_test.cpp
    LIBS calibformer::synth)
calibformer_add_test(refine_tests
    SOURCES refine/motion_test.cpp refine/image_features_test.cpp refine/lidar_features_test.cpp
            refine/objectives_test.cpp refine/refiner_test.cpp refine/visibility_test.cpp
            refine/frames_test.cpp refine/scan_test.cpp refine/determinacy_test.cpp
            refine/pairing_test.cpp refine/check_test.cpp refine/uncertainty_test.cpp
            refine/rig_fit_test.cpp
    LIBS calibformer::refine calibformer::synth)
calibformer_add_test(refine_integration_tests LABEL integration
    SOURCES refine/refine_integration_test.cpp
    LIBS calibformer::refine calibformer_testutil_drive)
# Fuzz replay: fuzz/regressions/ through the fuzz targets' bodies, no libFuzzer.
set(_fuzz_targets ${PROJECT_SOURCE_DIR}/fuzz/targets)
calibformer_add_test(fuzz_replay_tests
    SOURCES fuzz/replay_test.cpp ${_fuzz_targets}/target_util.cpp
            ${_fuzz_targets}/calib_targets.cpp ${_fuzz_targets}/data_targets.cpp
            ${_fuzz_targets}/config_target.cpp
    LIBS calibformer::io calibformer::config)
target_include_directories(fuzz_replay_tests PRIVATE ${_fuzz_targets})

if(CALIBFORMER_BUILD_APPS)
  calibformer_add_test(cli_geometry_tests LABEL integration
      SOURCES cli/project_cli_test.cpp cli/refine_cli_test.cpp cli/camera_cli_test.cpp
              cli/lidar_cli_test.cpp cli/synth_cli_test.cpp cli/help_defaults_cli_test.cpp
      LIBS calibformer::synth calibformer::refine nlohmann_json::nlohmann_json)
  add_dependencies(cli_geometry_tests calibformer)
  # The command loads no ATLAS library (cmake/CalibformerBlas.cmake): ATLAS's sgemm_ would
  # serve LibTorch's matrix products too.
  add_test(NAME CommandLoadsNoAtlasBlas
      COMMAND sh -c "ldd \"$1\" | grep -i atlas && exit 1; exit 0" sh $<TARGET_FILE:calibformer>)
  if(CALIBFORMER_WITH_TORCH)
    set_tests_properties(CommandLoadsNoAtlasBlas PROPERTIES LABELS unit_torch TIMEOUT 60)
  else()
    set_tests_properties(CommandLoadsNoAtlasBlas PROPERTIES LABELS unit TIMEOUT 60)
  endif()
endif()

if(NOT CALIBFORMER_WITH_TORCH)
  return()
endif()

# ---- the network half (LibTorch) ----
calibformer_add_test(tensor_tests TORCH
    SOURCES tensor/se3_test.cpp tensor/lidar_image_test.cpp tensor/flow_solve_test.cpp
            tensor/device_test.cpp
    LIBS calibformer::tensor)
calibformer_add_test(tensor_gpu_tests LABEL gpu TORCH
    SOURCES tensor/lidar_image_gpu_test.cpp
    LIBS calibformer::tensor)
calibformer_add_test(tensor_integration_tests LABEL integration TORCH
    SOURCES geometry/projection_integration_test.cpp
    LIBS calibformer::tensor calibformer::dataset)
calibformer_add_test(dataset_tests TORCH
    SOURCES dataset/dataset_test.cpp dataset/network_image_test.cpp
    LIBS calibformer::dataset)
calibformer_add_test(dataset_integration_tests LABEL integration TORCH
    SOURCES dataset/kitti_integration_test.cpp
    LIBS calibformer::dataset)
calibformer_add_test(checkpoint_replay_tests TORCH
    SOURCES fuzz/checkpoint_replay_test.cpp ${_fuzz_targets}/target_util.cpp
            ${_fuzz_targets}/checkpoint_target.cpp
    LIBS calibformer::model)
target_include_directories(checkpoint_replay_tests PRIVATE ${_fuzz_targets})

# --- model tests ---
calibformer_add_test(model_tests TORCH
    SOURCES model/deform_conv_test.cpp model/correlation_test.cpp model/swin_test.cpp
            model/resnet_test.cpp model/dla_up_test.cpp model/calib_net_test.cpp
            train/losses_test.cpp
    LIBS calibformer::model calibformer::train)
calibformer_add_test(model_slow_tests LABEL slow TORCH
    SOURCES model/calib_net_slow_test.cpp
    LIBS calibformer::model calibformer::train)

# Shipped models: export, verified loading, float16 weights (model/shipped.h, train/export_model.h).
calibformer_add_test(shipped_model_tests TORCH SOURCES model/shipped_test.cpp
    LIBS calibformer::train nlohmann_json::nlohmann_json)

# --- train tests ---
calibformer_add_test(trainer_tests TORCH SOURCES train/trainer_test.cpp LIBS calibformer::train)
# Data parallel: the gtest launches ranks of distributed_worker (a test-only program) over loopback.
add_executable(distributed_worker train/distributed_worker.cpp)
target_link_libraries(distributed_worker PRIVATE calibformer::train calibformer_testutil_torch)
target_precompile_headers(distributed_worker REUSE_FROM calibformer_testutil_torch)
calibformer_set_warnings(distributed_worker)
calibformer_add_test(distributed_tests LABEL integration TORCH
    SOURCES train/distributed_test.cpp
    LIBS calibformer::train)
target_compile_definitions(distributed_tests PRIVATE
    CALIBFORMER_DISTRIBUTED_WORKER="$<TARGET_FILE:distributed_worker>")
add_dependencies(distributed_tests distributed_worker)

# Tiny synthetic set -> training -> checkpoint -> evaluator: the end-to-end check of training.
calibformer_add_test(train_end_to_end_tests LABEL integration TORCH
    SOURCES train/end_to_end_test.cpp
    LIBS calibformer::synth calibformer::train calibformer::eval)

# --- calibrate tests ---
calibformer_add_test(calibrate_tests TORCH
    SOURCES calibrate/fusion_test.cpp calibrate/accept_stage_test.cpp
    LIBS calibformer::calibrate)
calibformer_add_test(calibrate_integration_tests LABEL integration TORCH
    SOURCES calibrate/refine_origins_test.cpp
    LIBS calibformer::calibrate calibformer_testutil_drive)

# --- eval tests ---
calibformer_add_test(eval_tests TORCH
    SOURCES eval/report_test.cpp eval/evaluator_test.cpp
    LIBS calibformer::eval calibformer::calibrate calibformer::train nlohmann_json::nlohmann_json)

# --- cli tests ---
if(CALIBFORMER_BUILD_APPS)
  calibformer_add_test(cli_tests LABEL integration TORCH
      SOURCES cli/train_distributed_cli_test.cpp cli/calibrate_cli_test.cpp cli/flags_cli_test.cpp
      LIBS calibformer::dataset calibformer::calibrate nlohmann_json::nlohmann_json)
  add_dependencies(cli_tests calibformer)
  # Shipped models (export-model, calibrate's default network) and `calibformer adapt`.
  calibformer_add_test(models_cli_tests LABEL integration TORCH
      SOURCES cli/shipped_model_cli_test.cpp cli/adapt_cli_test.cpp
      LIBS calibformer::train nlohmann_json::nlohmann_json)
  add_dependencies(models_cli_tests calibformer)
  # Kills (SIGKILL) and full disks (RLIMIT_FSIZE) of the real command (docs/reliability.md).
  calibformer_add_test(reliability_tests LABEL integration TORCH
      SOURCES cli/reliability_cli_test.cpp
      LIBS calibformer::train calibformer::dataset)
  add_dependencies(reliability_tests calibformer)
  # scripts/reproduce_paper.sh end to end on tiny KITTI-layout data (tests/scripts/).
  add_test(NAME ReproducePaperScript
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/reproduce_paper_test.sh
              $<TARGET_FILE:calibformer> ${PROJECT_SOURCE_DIR} ${CALIBFORMER_SHARED_DIR})
  set_tests_properties(ReproducePaperScript PROPERTIES LABELS integration_torch TIMEOUT 900)
endif()

