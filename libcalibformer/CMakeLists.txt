# One STATIC target per module; target_link_libraries enforces the module DAG of STYLE.md.
# PCH names the headers a module precompiles; PCH_FROM <module> takes that module's precompiled
# header instead (a LibTorch one is 300-550 MB, so modules with the same headers share one).
function(calibformer_add_module name)
  cmake_parse_arguments(ARG "" "PCH_FROM" "SOURCES;DEPS;PRIVATE_DEPS;PCH" ${ARGN})
  add_library(calibformer_${name} STATIC ${ARG_SOURCES})
  add_library(calibformer::${name} ALIAS calibformer_${name})
  target_include_directories(calibformer_${name} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(calibformer_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  if(ARG_PCH)
    target_precompile_headers(calibformer_${name} PRIVATE ${ARG_PCH})
  elseif(ARG_PCH_FROM)
    target_precompile_headers(calibformer_${name} REUSE_FROM calibformer_${ARG_PCH_FROM})
  endif()
  calibformer_set_warnings(calibformer_${name})
endfunction()

# ---- torch-free modules: the geometric core (CALIBFORMER_WITH_TORCH=OFF builds only these) ----
calibformer_add_module(core
    SOURCES src/core/file_util.cpp src/core/keyed_rng.cpp src/core/progress.cpp
            src/core/zip_check.cpp src/core/threads.cpp src/core/sha256.cpp
    PRIVATE_DEPS ZLIB::ZLIB)

# Lens models (camera.h); Ceres for its Jet type only (header-only use).
calibformer_add_module(camera
    SOURCES src/camera/camera.cpp
    DEPS calibformer::core Eigen3::Eigen
    PRIVATE_DEPS Ceres::ceres)

calibformer_add_module(geometry
    SOURCES src/geometry/pose.cpp src/geometry/perturbation.cpp src/geometry/pose_error.cpp
            src/geometry/lidar_image.cpp src/geometry/input_geometry.cpp
    DEPS calibformer::core Eigen3::Eigen
    PCH <Eigen/Dense>)

calibformer_add_module(config
    SOURCES src/config/model_config.cpp src/config/calib_config.cpp src/config/config_io.cpp
            src/config/train_config.cpp
    DEPS calibformer::core
    PRIVATE_DEPS yaml-cpp)

# Readers and writers of calibrations, scans, images, poses and JSON.
calibformer_add_module(io
    SOURCES src/io/velodyne_io.cpp src/io/image_io.cpp src/io/kitti_text.cpp
            src/io/kitti_calib.cpp src/io/calib_writer.cpp src/io/kitti_sequence.cpp
            src/io/perturbation_file.cpp src/io/pinhole_view.cpp src/io/camera_calib.cpp
            src/io/calib_yaml.cpp src/io/opencv_xml.cpp src/io/ros_calib.cpp src/io/opencv_calib.cpp
            src/io/kalibr_calib.cpp src/io/kitti360_calib.cpp src/io/rig.cpp
            src/io/cloud_fields.cpp src/io/pcd.cpp src/io/ply.cpp src/io/cloud_writer.cpp
    DEPS calibformer::geometry calibformer::camera calibformer_opencv
         nlohmann_json::nlohmann_json
    PRIVATE_DEPS yaml-cpp
    PCH_FROM geometry)

calibformer_add_module(viz
    SOURCES src/viz/overlay.cpp src/viz/plot.cpp
    DEPS calibformer::geometry calibformer::camera calibformer_opencv)

# --- synth (synthetic KITTI-layout sequences) ---
calibformer_add_module(synth
    SOURCES src/synth/primitives.cpp src/synth/bvh.cpp src/synth/material.cpp
            src/synth/road_layout.cpp src/synth/scene.cpp src/synth/trajectory.cpp
            src/synth/street_generator.cpp src/synth/street_buildings.cpp
            src/synth/street_objects.cpp src/synth/street_vehicles.cpp
            src/synth/camera_sim.cpp src/synth/lidar_sim.cpp src/synth/kitti_rig.cpp
            src/synth/synth_config.cpp src/synth/synth_sequence.cpp src/synth/dataset_writer.cpp
            src/synth/randomise.cpp
    DEPS calibformer::io calibformer::geometry calibformer::core Eigen3::Eigen
    PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads
    PCH_FROM geometry)

# --- refine (geometric refinement; needs no network) ---
calibformer_add_module(refine
    SOURCES src/refine/update.cpp src/refine/image_features.cpp src/refine/scan.cpp
            src/refine/lidar_features.cpp src/refine/visibility.cpp src/refine/motion.cpp
            src/refine/objectives.cpp src/refine/refiner.cpp src/refine/frames.cpp
            src/refine/report.cpp src/refine/covariance.cpp src/refine/determinacy.cpp
            src/refine/uncertainty.cpp
            src/refine/pairing.cpp src/refine/check.cpp src/refine/rig_fit.cpp
    DEPS calibformer::io calibformer::geometry calibformer::core calibformer::viz Ceres::ceres
    PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads
    PCH <Eigen/Dense> <ceres/ceres.h>)
# The objectives evaluate Ceres Jets: thousands of tiny Eigen operations on 6-vectors a sample.
# GCC's default inlining budget leaves many of them as calls, which made a refinement 2.0-2.3
# times slower (docs/experiments/refine_inlining.md). A larger budget for this module only costs
# it a few seconds of compilation.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(calibformer_refine PRIVATE
      --param=inline-unit-growth=400 --param=large-function-growth=1000
      --param=max-inline-insns-auto=200)
endif()

if(CALIBFORMER_WITH_TORCH)
# ---- torch modules: the network, its data and everything that runs it ----
# Geometry on tensors (batched SE(3), the LiDAR image and calibration flow, the flow solve) and
# the device choice.
calibformer_add_module(tensor
    SOURCES src/tensor/device.cpp src/tensor/se3.cpp src/tensor/lidar_image.cpp
            src/tensor/flow_solve.cpp
    DEPS calibformer::geometry calibformer::core torch
    PCH <torch/types.h> <Eigen/Dense>)

# Samples, loaders and network inputs.
calibformer_add_module(dataset
    SOURCES src/dataset/kitti_dataset.cpp src/dataset/sample.cpp src/dataset/loader.cpp
            src/dataset/network_input.cpp src/dataset/raw_drives.cpp src/dataset/scan_tensor.cpp
    DEPS calibformer::io calibformer::tensor calibformer::config calibformer_opencv
    PCH_FROM tensor)

calibformer_add_module(model
    SOURCES src/model/flops.cpp src/model/resnet.cpp src/model/deform_conv.cpp
            src/model/dla_up.cpp src/model/correlation.cpp src/model/dense_block.cpp
            src/model/swin.cpp src/model/pose_decoder.cpp src/model/pose_head.cpp
            src/model/calib_net.cpp src/model/model_info.cpp src/model/weights.cpp
            src/model/shipped.cpp
    DEPS calibformer::tensor calibformer::config
    PRIVATE_DEPS nlohmann_json::nlohmann_json
    PCH <torch/nn.h>)

calibformer_add_module(train
    SOURCES src/train/losses.cpp src/train/checkpoint.cpp src/train/schedule.cpp
            src/train/training_log.cpp src/train/trainer.cpp src/train/distributed.cpp
            src/train/export_model.cpp src/train/adapt.cpp
    DEPS calibformer::model calibformer::tensor calibformer::dataset calibformer::viz
    PRIVATE_DEPS nlohmann_json::nlohmann_json
    PCH_FROM tensor)
# Data parallel on CUDA through NCCL (src/train/distributed.cpp); off by default because official
# LibTorch does not ship nccl.h. Without it, CUDA runs communicate with Gloo via host memory.
if(CALIBFORMER_USE_NCCL)
  find_path(CALIBFORMER_NCCL_INCLUDE nccl.h)
  if(NOT CALIBFORMER_NCCL_INCLUDE)
    message(FATAL_ERROR "CALIBFORMER_USE_NCCL=ON but nccl.h was not found; set CALIBFORMER_NCCL_INCLUDE")
  endif()
  target_include_directories(calibformer_train SYSTEM PRIVATE ${CALIBFORMER_NCCL_INCLUDE})
  target_compile_definitions(calibformer_train PRIVATE CALIBFORMER_USE_NCCL)
endif()

# --- inference (the network stage per frame: passes, hypotheses, flow solve; no Ceres) ---
calibformer_add_module(inference
    SOURCES src/inference/network_stage.cpp
    DEPS calibformer::model calibformer::dataset calibformer::tensor
    PCH_FROM tensor)

# --- calibrate (network cascade, fusion, refinement, score; no ground truth, no trainer) ---
calibformer_add_module(calibrate
    SOURCES src/calibrate/fusion.cpp src/calibrate/calibrate.cpp src/calibrate/report.cpp
    DEPS calibformer::inference calibformer::dataset calibformer::geometry calibformer::refine
    PRIVATE_DEPS nlohmann_json::nlohmann_json
    PCH_FROM tensor)

# --- eval (Evaluator, metrics, reports) ---
calibformer_add_module(eval
    SOURCES src/eval/evaluator.cpp src/eval/report.cpp src/eval/table.cpp src/eval/figures.cpp
            src/eval/paper_tables.cpp
    DEPS calibformer::inference calibformer::dataset calibformer::model calibformer::geometry
         calibformer::viz
    PRIVATE_DEPS nlohmann_json::nlohmann_json calibformer_opencv
    PCH_FROM tensor)
endif()

# Umbrella target for apps, tests and benchmarks.
add_library(calibformer_all INTERFACE)
add_library(calibformer::calibformer ALIAS calibformer_all)
get_property(_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
foreach(_t IN LISTS _targets)
  if(_t MATCHES "^calibformer_" AND NOT _t STREQUAL "calibformer_all")
    target_link_libraries(calibformer_all INTERFACE ${_t})
  endif()
endforeach()
