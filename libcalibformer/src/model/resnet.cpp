#include "calibformer/model/resnet.h"

#include <fstream>
#include <iterator>
#include <set>

#include <c10/util/StringUtil.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/pooling.h>
#include <torch/serialize.h>

#include "calibformer/core/error.h"
#include "calibformer/model/flops.h"

namespace calibformer::model {
namespace F = torch::nn::functional;
namespace {

torch::nn::Conv2d conv3x3(int64_t in, int64_t out, int64_t stride) {
  return torch::nn::Conv2d(
      torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1).bias(false));
}

/// torchvision's ResNet init: kaiming_normal_(fan_out, relu) for convs, BN weight 1, bias 0.
void init_resnet(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& m : module.modules(/*include_self=*/false)) {
    if (auto* conv = m->as<torch::nn::Conv2d>()) {
      torch::nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanOut, torch::kReLU);
    } else if (auto* bn = m->as<torch::nn::BatchNorm2d>()) {
      bn->weight.fill_(1.0);
      bn->bias.zero_();
    }
  }
}

}  // namespace

BasicBlockImpl::BasicBlockImpl(const BasicBlockOptions& o) {
  conv1_ = register_module("conv1", conv3x3(o.in_planes(), o.planes(), o.stride()));
  bn1_ = register_module("bn1", torch::nn::BatchNorm2d(o.planes()));
  conv2_ = register_module("conv2", conv3x3(o.planes(), o.planes(), 1));
  bn2_ = register_module("bn2", torch::nn::BatchNorm2d(o.planes()));
  if (o.stride() != 1 || o.in_planes() != o.planes()) {
    down_conv_ = torch::nn::Conv2d(
        torch::nn::Conv2dOptions(o.in_planes(), o.planes(), 1).stride(o.stride()).bias(false));
    down_bn_ = torch::nn::BatchNorm2d(o.planes());
    register_module("downsample", torch::nn::Sequential(down_conv_, down_bn_));
  }
}

torch::Tensor BasicBlockImpl::forward(const torch::Tensor& x) {
  auto out = F::relu(bn1_(counted_conv(conv1_, x)));
  out = bn2_(counted_conv(conv2_, out));
  const auto identity = down_conv_ ? down_bn_(counted_conv(down_conv_, x)) : x;
  return F::relu(out + identity);
}

ResNet18Impl::ResNet18Impl(const ResNet18Options& options) : options_(options) {
  const auto& w = options.widths();
  TORCH_CHECK(w.size() == 4, "ResNet18: widths must have 4 entries, got ", w.size());
  conv1_ = register_module(
      "conv1", torch::nn::Conv2d(torch::nn::Conv2dOptions(options.in_channels(), w[0], 7)
                                     .stride(2)
                                     .padding(3)
                                     .bias(false)));
  bn1_ = register_module("bn1", torch::nn::BatchNorm2d(w[0]));
  int64_t in = w[0];
  for (int64_t i = 0; i < 4; ++i) {
    const int64_t stride = i == 0 ? 1 : 2;
    torch::nn::Sequential layer(BasicBlock(BasicBlockOptions(in, w[i]).stride(stride)),
                                BasicBlock(BasicBlockOptions(w[i], w[i])));
    layers_.push_back(register_module(c10::str("layer", i + 1), layer));
    in = w[i];
  }
  init_resnet(*this);
}

ResNetFeatures ResNet18Impl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 4 && x.size(1) == options_.in_channels() && x.size(2) % 32 == 0 &&
                  x.size(3) % 32 == 0,
              "ResNet18: expected [B, ", options_.in_channels(),
              ", H, W] with H, W divisible by 32, got ", x.sizes());
  auto y = F::relu(bn1_(counted_conv(conv1_, x)));
  y = F::max_pool2d(y, F::MaxPool2dFuncOptions(3).stride(2).padding(1));
  ResNetFeatures out;
  for (auto& layer : layers_) {
    y = layer->forward(y);
    out.stages.push_back(y);
  }
  return out;
}

void load_resnet18_weights(ResNet18& net, const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(c10::str("cannot open ResNet-18 weights '", path.string(), "'"));
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  torch::IValue value;
  try {
    value = torch::pickle_load(bytes);
  } catch (const c10::Error& e) {
    throw FormatError(
        c10::str(path.string(), ": not a torch.save file: ", e.what_without_backtrace()));
  }
  if (!value.isGenericDict()) {
    throw FormatError(c10::str(path.string(),
                               ": expected a dict of tensors (save with "
                               "torch.save(dict(model.state_dict()), f))"));
  }
  std::map<std::string, torch::Tensor> loaded;
  for (const auto& kv : value.toGenericDict()) {
    if (!kv.key().isString() || !kv.value().isTensor()) {
      throw FormatError(c10::str(path.string(), ": entries must map names to tensors"));
    }
    loaded[kv.key().toStringRef()] = kv.value().toTensor();
  }
  auto targets = net->named_parameters(true);
  for (const auto& b : net->named_buffers(true)) targets.insert(b.key(), b.value());
  std::set<std::string> used;
  torch::NoGradGuard no_grad;
  for (auto& t : targets) {
    const auto it = loaded.find(t.key());
    if (it == loaded.end()) {
      throw FormatError(c10::str(path.string(), ": missing key '", t.key(), "'"));
    }
    if (it->second.sizes() != t.value().sizes()) {
      throw FormatError(c10::str(path.string(), ": '", t.key(), "' has shape ", it->second.sizes(),
                                 ", expected ", t.value().sizes()));
    }
    t.value().copy_(it->second);
    used.insert(t.key());
  }
  for (const auto& kv : loaded) {
    if (used.count(kv.first) == 0 && kv.first.rfind("fc.", 0) != 0) {
      throw FormatError(c10::str(path.string(), ": unexpected key '", kv.first, "'"));
    }
  }
}

}  // namespace calibformer::model
