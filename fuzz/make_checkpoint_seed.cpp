// Writes the seed of the checkpoint target: a checkpoint archive as train::save_checkpoint lays
// it out (the embedded config of `base.yaml`, or the defaults, and a small "model" archive),
// without building a network. Usage: make_checkpoint_seed OUT.pt [CONFIG.yaml]
#include <cstdio>
#include <exception>

#include <torch/serialize/output-archive.h>
#include <torch/types.h>

#include "calibformer/config/config_io.h"
#include "calibformer/model/weights.h"

int main(int argc, char** argv) {
  namespace cf = calibformer;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.pt [CONFIG.yaml]\n", argv[0]);
    return 2;
  }
  try {
    const cf::config::CalibConfig cfg =
        argc > 2 ? cf::config::load_config(argv[2]) : cf::config::CalibConfig{};
    torch::serialize::OutputArchive model;
    model.write("head.weight", torch::arange(6, torch::kFloat32).view({2, 3}));
    torch::serialize::OutputArchive archive;
    archive.write(cf::model::kCheckpointModelKey, model);
    archive.write(cf::model::kCheckpointStateKey, torch::zeros({4}, torch::kInt64));
    archive.write(cf::model::kCheckpointConfigKey,
                  cf::model::text_to_tensor(cf::config::config_to_yaml(cfg)));
    archive.save_to(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_checkpoint_seed: %s\n", e.what());
    return 1;
  }
  return 0;
}
