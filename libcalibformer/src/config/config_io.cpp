#include "calibformer/config/config_io.h"

#include <algorithm>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "calibformer/core/error.h"
#include "calibformer/core/file_util.h"
#include "calibformer/core/str.h"

namespace calibformer::config {
namespace {

/// One leaf field: a dotted key with a setter from YAML and a getter to YAML.
struct Field {
  std::string key;
  std::function<void(const YAML::Node&)> set;
  std::function<YAML::Node()> get;
};

template <typename T>
Field bind_field(const std::string& key, T& ref) {
  T* p = &ref;  // not [&ref]: that would capture this function's reference parameter
  return {key, [p](const YAML::Node& n) { *p = n.as<T>(); }, [p]() { return YAML::Node(*p); }};
}

template <typename E>
Field bind_enum(const std::string& key, E& ref, const std::map<std::string, E>& names) {
  E* p = &ref;
  return {key,
          [p, names, key](const YAML::Node& n) {
            const auto s = n.as<std::string>();
            const auto it = names.find(s);
            if (it == names.end()) {
              std::string options;
              for (const auto& kv : names) options += (options.empty() ? "" : " | ") + kv.first;
              throw ConfigError(str(key, " = ", s, ", expected ", options));
            }
            *p = it->second;
          },
          [p, names]() {
            for (const auto& kv : names) {
              if (kv.second == *p) return YAML::Node(kv.first);
            }
            return YAML::Node();
          }};
}

/// The fields of the network (`model.`).
std::vector<Field> model_fields(ModelConfig& m) {
  return {bind_field("model.d_model", m.d_model),
          bind_enum("model.encoder", m.encoder,
                    {{"swin", EncoderType::kSwin}, {"none", EncoderType::kNone}}),
          bind_enum("model.regressor", m.regressor,
                    {{"transformer", RegressorType::kTransformer}, {"mlp", RegressorType::kMlp}}),
          bind_field("model.backbone.widths", m.backbone.widths),
          bind_field("model.backbone.camera_channels", m.backbone.camera_channels),
          bind_field("model.backbone.lidar_channels", m.backbone.lidar_channels),
          bind_field("model.dla.upsampling_rate", m.dla.upsampling_rate),
          bind_field("model.dla.out_channels", m.dla.out_channels),
          bind_field("model.dla.deformable_groups", m.dla.deformable_groups),
          bind_enum("model.correlation.mode", m.correlation.mode,
                    {{"multi_head", CorrelationMode::kMultiHead},
                     {"dot_product", CorrelationMode::kDotProduct}}),
          bind_field("model.correlation.num_heads", m.correlation.num_heads),
          bind_field("model.correlation.head_dim", m.correlation.head_dim),
          bind_field("model.correlation.max_displacement", m.correlation.max_displacement),
          bind_field("model.correlation.geometry_features", m.correlation.geometry_features),
          bind_field("model.dense.num_layers", m.dense.num_layers),
          bind_field("model.dense.growth_rate", m.dense.growth_rate),
          bind_field("model.swin.depth", m.swin.depth),
          bind_field("model.swin.num_heads", m.swin.num_heads),
          bind_field("model.swin.window_size", m.swin.window_size),
          bind_field("model.swin.mlp_ratio", m.swin.mlp_ratio),
          bind_field("model.decoder.num_layers", m.decoder.num_layers),
          bind_field("model.decoder.num_heads", m.decoder.num_heads),
          bind_field("model.decoder.ffn_dim", m.decoder.ffn_dim),
          bind_field("model.decoder.num_queries", m.decoder.num_queries),
          bind_field("model.decoder.pos_hidden", m.decoder.pos_hidden),
          bind_field("model.head.hidden_dim", m.head.hidden_dim)};
}

/// The fields of the loss (`loss.`) and of the training data (`data.`).
std::vector<Field> loss_and_data_fields(CalibConfig& c) {
  return {bind_field("loss.lambda_t", c.loss.lambda_t),
          bind_field("loss.lambda_r", c.loss.lambda_r),
          bind_field("loss.lambda_p", c.loss.lambda_p),
          bind_field("loss.smooth_l1_beta", c.loss.smooth_l1_beta),
          bind_field("loss.num_points", c.loss.num_points),
          bind_field("loss.lambda_match", c.loss.lambda_match),
          bind_field("data.max_translation_m", c.data.max_translation_m),
          bind_field("data.max_rotation_deg", c.data.max_rotation_deg),
          bind_field("data.sampler", c.data.sampler),
          bind_field("data.photometric", c.data.photometric),
          bind_field("data.brightness", c.data.brightness),
          bind_field("data.contrast", c.data.contrast),
          bind_field("data.saturation", c.data.saturation),
          bind_field("data.val_fraction", c.data.val_fraction),
          bind_field("data.max_val_frames", c.data.max_val_frames)};
}

/// The fields of the optimisation (`train.`).
std::vector<Field> train_fields(TrainConfig& t) {
  return {bind_field("train.lr", t.lr),
          bind_field("train.weight_decay", t.weight_decay),
          bind_enum("train.schedule", t.schedule,
                    {{"constant", LrSchedule::kConstant},
                     {"cosine", LrSchedule::kCosine},
                     {"step", LrSchedule::kStep}}),
          bind_field("train.warmup_steps", t.warmup_steps),
          bind_field("train.min_lr_ratio", t.min_lr_ratio),
          bind_field("train.step_epochs", t.step_epochs),
          bind_field("train.step_gamma", t.step_gamma),
          bind_field("train.grad_clip_norm", t.grad_clip_norm),
          bind_field("train.batch_size", t.batch_size),
          bind_field("train.epochs", t.epochs),
          bind_field("train.num_workers", t.num_workers),
          bind_field("train.prefetch", t.prefetch),
          bind_field("train.seed", t.seed),
          bind_field("train.amp", t.amp),
          bind_field("train.val_every_epochs", t.val_every_epochs),
          bind_field("train.checkpoint_every_steps", t.checkpoint_every_steps)};
}

/// Every field of CalibConfig, bound to `c`. Listing them once keeps load, save and --set in sync.
std::vector<Field> fields_of(CalibConfig& c) {
  std::vector<Field> fields = {bind_field("input.pad_width", c.input.pad_width),
                               bind_field("input.pad_height", c.input.pad_height),
                               bind_field("input.net_width", c.input.net_width),
                               bind_field("input.net_height", c.input.net_height),
                               bind_field("input.max_depth_m", c.input.max_depth_m)};
  for (auto more : {model_fields(c.model), loss_and_data_fields(c), train_fields(c.train)}) {
    for (auto& f : more) fields.push_back(std::move(f));
  }
  return fields;
}

/// Sets one dotted key of the config that `fields` is bound to; errors name the key and the
/// origin (file or "--set").
void set_field(const std::vector<Field>& fields,
               const std::string& key,
               const YAML::Node& value,
               const std::string& origin) {
  for (const auto& f : fields) {
    if (f.key != key) continue;
    try {
      f.set(value);
    } catch (const ConfigError& e) {
      throw ConfigError(str(origin, ": ", e.what()));
    } catch (const YAML::Exception& e) {
      throw ConfigError(str(origin, ": ", key, ": cannot parse value: ", e.msg));
    }
    return;
  }
  throw ConfigError(str(origin, ": unknown key '", key, "'"));
}

/// Deepest mapping apply_node enters; configs nest 2 (model.backbone.widths is a leaf).
constexpr std::ptrdiff_t kMaxMapDepth = 8;

/// Walks a YAML map and applies each leaf (scalar or sequence) as a dotted key to the config
/// that `fields` is bound to (bound once per file: binding costs more than parsing a key).
void apply_node(const std::vector<Field>& fields,
                const YAML::Node& node,
                const std::string& prefix,
                const std::string& origin) {
  if (!node.IsMap()) {
    throw ConfigError(
        str(origin, ": '", prefix.empty() ? "<root>" : prefix, "' must be a mapping"));
  }
  std::set<std::string> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {
      throw ConfigError(
          str(origin, ": a key under '", prefix.empty() ? "<root>" : prefix, "' is not a name"));
    }
    const auto name = kv.first.Scalar();
    const auto key = prefix.empty() ? name : prefix + "." + name;
    // yaml-cpp keeps repeated keys; with aliases, 3 KB of them made 10^6 set_field calls.
    if (!seen.insert(name).second) {
      throw ConfigError(str(origin, ": key '", key, "' appears twice, expected once"));
    }
    if (prefix.empty() && name == "base") continue;
    if (kv.second.IsMap()) {
      // `&a {x: *a}` (a YAML alias to the map that holds it) would nest forever.
      if (std::count(key.begin(), key.end(), '.') >= kMaxMapDepth) {
        throw ConfigError(str(origin, ": unknown key '", key, "' (mappings nested deeper ", "than ",
                              kMaxMapDepth, " levels, expected at most 2)"));
      }
      apply_node(fields, kv.second, key, origin);
    } else {
      set_field(fields, key, kv.second, origin);
    }
  }
}

/// Deepest flow nesting ([ and {) a config may have. yaml-cpp parses nesting by recursion, so
/// a file of a few KB of '[' would overflow the stack; a config needs 2 levels.
constexpr int kMaxFlowDepth = 64;

/// @throws ConfigError naming the line when flow collections nest deeper than kMaxFlowDepth
/// (brackets inside quotes and comments are not counted).
void check_flow_depth(const std::string& text, const std::string& origin) {
  int depth = 0, line = 1;
  char quote = 0;
  bool comment = false;
  for (const char c : text) {
    if (c == '\n') {
      ++line;
      comment = false;
      if (quote == 0) continue;
    }
    if (comment) continue;
    if (quote != 0) {
      if (c == quote) quote = 0;
      continue;
    }
    if (c == '#') {
      comment = true;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxFlowDepth) {
        throw ConfigError(str(origin, ":", line, ": collections nested deeper than ", kMaxFlowDepth,
                              " levels, expected a calibformer config"));
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

/// Parses YAML text; every yaml-cpp failure becomes a ConfigError naming `origin` and the line.
YAML::Node parse_yaml(const std::string& text, const std::string& origin) {
  check_flow_depth(text, origin);
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(str(origin, ":", e.mark.line + 1, ": ", e.msg));
  }
}

/// Loads `path` and its `base:` chain; `chain` holds the files already open, so a loop is named.
CalibConfig load_recursive(const std::filesystem::path& path,
                           std::vector<std::filesystem::path>& chain) {
  std::error_code ec;
  std::filesystem::path canonical = std::filesystem::weakly_canonical(path, ec);
  if (ec) canonical = path;
  for (const auto& open : chain) {
    if (open != canonical) continue;
    std::string loop;
    for (const auto& p : chain) loop += p.string() + " -> ";
    throw ConfigError(str(path.string(), ": `base:` loop (", loop, canonical.string(),
                          "), expected a chain that ends"));
  }
  if (chain.size() >= 16) {
    throw ConfigError(str(path.string(), ": `base:` chain deeper than 16"));
  }
  chain.push_back(canonical);
  // The error_code overload: a name too long for the file system must not throw
  // std::filesystem::filesystem_error past the config errors.
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError(str("cannot open config '", path.string(), "'",
                      ec ? str(" (", ec.message(), ")") : std::string()));
  }
  const YAML::Node root =
      parse_yaml(core::read_file(path, core::kMaxSmallTextBytes, "config"), path.string());
  CalibConfig cfg;
  if (root.IsNull()) return cfg;
  if (root.IsMap() && root["base"]) {
    const YAML::Node base_node = root["base"];
    if (!base_node.IsScalar()) {
      throw ConfigError(str(path.string(), ": base: expected a file name"));
    }
    const auto base = path.parent_path() / base_node.Scalar();
    try {
      cfg = load_recursive(base, chain);
    } catch (const IoError& e) {
      throw IoError(str(path.string(), ": base: ", e.what()));
    }
  }
  apply_node(fields_of(cfg), root, "", path.string());
  return cfg;
}

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream in(key);
  for (std::string part; std::getline(in, part, '.');) parts.push_back(part);
  return parts;
}

}  // namespace

CalibConfig load_config(const std::filesystem::path& path) {
  std::vector<std::filesystem::path> chain;
  CalibConfig cfg = load_recursive(path, chain);
  try {
    cfg.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(str(path.string(), ": ", e.what()));
  }
  return cfg;
}

CalibConfig config_from_yaml(const std::string& yaml, const std::string& origin) {
  CalibConfig cfg;
  if (yaml.size() > core::kMaxSmallTextBytes) {
    throw ConfigError(str(origin, ": ", yaml.size(), " bytes of config, expected at most ",
                          core::kMaxSmallTextBytes));
  }
  const YAML::Node root = parse_yaml(yaml, origin);
  if (!root.IsNull()) apply_node(fields_of(cfg), root, "", origin);
  return cfg;
}

void apply_config_file(CalibConfig& cfg, const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError(str("cannot open config '", path.string(), "'",
                      ec ? str(" (", ec.message(), ")") : std::string()));
  }
  const YAML::Node root =
      parse_yaml(core::read_file(path, core::kMaxSmallTextBytes, "config"), path.string());
  if (root.IsNull()) return;
  if (root.IsMap() && root["base"]) {
    throw ConfigError(str(path.string(),
                          ": base: is not allowed here, expected keys that apply "
                          "over an existing config"));
  }
  apply_node(fields_of(cfg), root, "", path.string());
}

std::vector<std::string> differing_keys(const CalibConfig& a, const CalibConfig& b) {
  CalibConfig ca = a, cb = b;  // fields_of binds mutable references
  const auto fa = fields_of(ca), fb = fields_of(cb);
  const auto text = [](const YAML::Node& node) {
    YAML::Emitter out;
    out << YAML::Flow << node;
    return std::string(out.c_str());
  };
  std::vector<std::string> keys;
  for (size_t i = 0; i < fa.size() && i < fb.size(); ++i) {
    if (text(fa[i].get()) != text(fb[i].get())) keys.push_back(fa[i].key);
  }
  return keys;
}

void apply_override(CalibConfig& cfg, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError(str("--set '", assignment, "': expected KEY=VALUE"));
  }
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ConfigError(str("--set '", assignment, "': ", e.msg));
  }
  set_field(fields_of(cfg), assignment.substr(0, eq), value, "--set");
}

std::string config_to_yaml(const CalibConfig& cfg) {
  CalibConfig copy = cfg;  // fields_of binds mutable references
  // Fields are listed grouped by section, so one pass with a stack of open maps nests them.
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::vector<std::string> open;
  for (const auto& f : fields_of(copy)) {
    const auto parts = split_key(f.key);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) {
      ++common;
    }
    for (; open.size() > common; open.pop_back()) out << YAML::EndMap;
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      out << YAML::Key << parts[i] << YAML::Value << YAML::BeginMap;
      open.push_back(parts[i]);
    }
    const auto value = f.get();
    out << YAML::Key << parts.back() << YAML::Value;
    if (value.IsSequence()) out << YAML::Flow;
    out << value;
  }
  for (; !open.empty(); open.pop_back()) out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void save_config(const CalibConfig& cfg, const std::filesystem::path& path) {
  core::write_file_atomic(path, config_to_yaml(cfg));
}

}  // namespace calibformer::config
