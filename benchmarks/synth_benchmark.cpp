/// Speed of the synthetic dataset generator at KITTI size (1241 x 376 camera, 64 x 2083 LiDAR):
/// a whole frame (scene snapshot + camera + LiDAR), each sensor alone, and a frame written to
/// disk (PNG + BIN). Counters: frames/s and primary rays/s (camera pixels + LiDAR rays; shadow
/// and occlusion rays come on top). Usage: synth_benchmark [--benchmark_filter=...]
#include <filesystem>
#include <string>
#include <thread>

#include <benchmark/benchmark.h>

#include "calibformer/synth/dataset_writer.h"
#include "calibformer/synth/synth_sequence.h"

namespace {
using namespace calibformer;

synth::SynthConfig kitti_config(int threads) {
  synth::SynthConfig cfg;  // defaults: 1241 x 376, HDL-64E-like 64 x 2083
  cfg.threads = threads;
  cfg.num_sequences = 1;
  cfg.num_frames = 20;
  return cfg;
}

void set_counters(benchmark::State& state, int64_t frames, int64_t rays) {
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(rays), benchmark::Counter::kIsRate);
}

void BM_Frame(benchmark::State& state) {
  const synth::SynthConfig cfg = kitti_config(static_cast<int>(state.range(0)));
  const synth::SynthSequence seq(cfg, 0);
  int64_t frame = 0, rays = 0;
  for (auto _ : state) {
    const synth::SynthFrame f = seq.render(frame++ % cfg.num_frames);
    rays += f.image.width * f.image.height + f.scan.num_rays;
    benchmark::DoNotOptimize(f.scan.points.data());
  }
  set_counters(state, frame, rays);
}

void BM_Camera(benchmark::State& state) {
  const synth::SynthConfig cfg = kitti_config(static_cast<int>(state.range(0)));
  const synth::SynthSequence seq(cfg, 0);
  const synth::SceneSnapshot snap(seq.world().scene, 0.0);
  int64_t frames = 0;
  for (auto _ : state) {
    const auto img = synth::render_camera(snap, seq.T_world_camera(0), seq.camera(), cfg.camera,
                                          seq.key(0), true, cfg.threads);
    benchmark::DoNotOptimize(img.rgb.data());
    ++frames;
  }
  set_counters(state, frames, frames * cfg.camera.width * cfg.camera.height);
}

void BM_Lidar(benchmark::State& state) {
  const synth::SynthConfig cfg = kitti_config(static_cast<int>(state.range(0)));
  const synth::SynthSequence seq(cfg, 0);
  const synth::SceneSnapshot snap(seq.world().scene, 0.0);
  int64_t frames = 0, points = 0;
  for (auto _ : state) {
    const auto scan =
        synth::simulate_lidar(snap, seq.T_world_lidar(0), cfg.lidar, seq.key(0), cfg.threads);
    points += scan.num_points();
    ++frames;
  }
  set_counters(state, frames, frames * cfg.lidar.beams * cfg.lidar.columns);
  state.counters["points/scan"] = static_cast<double>(points) / static_cast<double>(frames);
}

/// The whole `calibformer synth` path: render, encode, write atomically (20-frame sequences).
void BM_WriteSequence(benchmark::State& state) {
  synth::SynthConfig cfg = kitti_config(static_cast<int>(state.range(0)));
  cfg.num_frames = 10;
  const auto dir = std::filesystem::temp_directory_path() / "calibformer_synth_benchmark";
  int64_t frames = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove_all(dir);
    state.ResumeTiming();
    synth::write_synth_dataset(cfg, dir, false);
    frames += cfg.num_frames;
  }
  std::filesystem::remove_all(dir);
  set_counters(
      state, frames,
      frames * (cfg.camera.width * cfg.camera.height + cfg.lidar.beams * cfg.lidar.columns));
}

BENCHMARK(BM_Frame)
    ->Name("Synth/Frame/W1241_H376_L64x2083/threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Camera)
    ->Name("Synth/Camera/W1241_H376/threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Lidar)
    ->Name("Synth/Lidar/L64x2083/threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WriteSequence)
    ->Name("Synth/WriteSequence/F10_W1241_H376/threads")
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext(
      "device",
      "CPU, " + std::to_string(std::thread::hardware_concurrency()) + " hardware threads");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
