#include "spikeservo/snn/snn_checkpoint.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <set>

namespace spikeservo::snn {

namespace {

constexpr std::string_view kModelPrefix = "model.";
constexpr std::string_view kExpAvgPrefix = "adam.exp_avg.";
constexpr std::string_view kExpAvgSqPrefix = "adam.exp_avg_sq.";
constexpr std::string_view kRunStatePrefix = "run.";

[[noreturn]] void fail(std::string_view source, std::string_view what) {
  throw CheckpointError(fmt::format("{}: {}", source, what));
}

template <class T>
std::vector<std::uint64_t> torch_shape(const T& t) {
  if constexpr (T::ColsAtCompileTime == 1) {
    return {static_cast<std::uint64_t>(t.rows())};
  } else {
    return {static_cast<std::uint64_t>(t.rows()), static_cast<std::uint64_t>(t.cols())};
  }
}

// Eigen column-major -> torch row-major.
template <class T>
std::vector<float> row_major(const T& t) {
  std::vector<float> out(static_cast<std::size_t>(t.size()));
  std::size_t k = 0;
  for (Eigen::Index r = 0; r < t.rows(); ++r) {
    for (Eigen::Index c = 0; c < t.cols(); ++c) out[k++] = t(r, c);
  }
  return out;
}

void append_tensors(std::vector<F32Tensor>& out, std::string_view prefix, const SnnParams<float>& p) {
  SnnParams<float>::for_each(
      [&](std::string_view name, const auto& t) {
        out.push_back({std::string(prefix) + std::string(name), torch_shape(t), row_major(t)});
      },
      p);
}

// Reads the eight tensors under `prefix` into a params object shaped for `model`, checking
// presence, dtype, shape and finiteness.
SnnParams<float> read_params(const SafetensorsView& view, std::string_view prefix, const SnnModelConfig& model,
                             std::string_view source) {
  SnnParams<float> p = SnnParams<float>::zeros(model);
  SnnParams<float>::for_each(
      [&](std::string_view short_name, auto& t) {
        const std::string name = std::string(prefix) + std::string(short_name);
        const auto it = view.tensors.find(name);
        if (it == view.tensors.end()) fail(source, fmt::format("missing tensor \"{}\"", name));
        const TensorInfo& info = it->second;
        if (info.dtype != "F32") fail(source, fmt::format("tensor \"{}\" has dtype {}, expected F32", name, info.dtype));
        const auto want = torch_shape(t);
        if (info.shape != want) {
          fail(source, fmt::format("tensor \"{}\" has shape [{}], expected [{}] for model.proj_hidden={}, model.neurons={}",
                                   name, fmt::join(info.shape, ", "), fmt::join(want, ", "), model.proj_hidden,
                                   model.neurons));
        }
        const auto bytes = view.bytes_of(info);
        std::size_t k = 0;
        for (Eigen::Index r = 0; r < t.rows(); ++r) {
          for (Eigen::Index c = 0; c < t.cols(); ++c, ++k) {
            float v;
            std::memcpy(&v, bytes.data() + k * sizeof(float), sizeof(float));
            if (!std::isfinite(v)) {
              const std::string index = t.cols() == 1 ? fmt::format("[{}]", r) : fmt::format("[{}, {}]", r, c);
              fail(source, fmt::format("tensor \"{}\" holds a non-finite value ({}) at {}", name, v, index));
            }
            t(r, c) = v;
          }
        }
      },
      p);
  return p;
}

std::set<std::string> names_with_prefix(std::string_view prefix) {
  std::set<std::string> s;
  for (const auto n : kTensorNames) s.insert(std::string(prefix) + std::string(n));
  return s;
}

void reject_unexpected(const SafetensorsView& view, const std::set<std::string>& allowed, std::string_view source) {
  for (const auto& [name, _] : view.tensors) {
    if (!allowed.contains(name)) fail(source, fmt::format("unexpected tensor \"{}\"", name));
  }
}

SafetensorsView parse(std::span<const std::uint8_t> bytes, std::string_view source) {
  try {
    return parse_safetensors(bytes);
  } catch (const SafetensorsError& e) {
    fail(source, e.what());
  }
}

std::string emit(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

// Wraps the model section so config errors name the full key ("model.neurons").
struct ModelSection {
  SnnModelConfig model;
  template <class V>
  void visit(V& v) {
    v("model", model);
  }
  void validate(const config::Checker& at) const { model.validate(at.at("model")); }
};

// A metadata string as a YAML node built in code (not parsed), so config errors carry no
// misleading line numbers: a list "[a, b, c]" becomes a sequence of scalars, anything else a scalar.
YAML::Node metadata_node(const std::string& value, const std::string& key, std::string_view source) {
  if (!value.starts_with('[')) return YAML::Node(value);
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception&) {
    fail(source, fmt::format("__metadata__ \"{}\" = \"{}\" is not a list", key, value));
  }
  if (!parsed.IsSequence()) fail(source, fmt::format("__metadata__ \"{}\" = \"{}\" is not a list", key, value));
  YAML::Node seq(YAML::NodeType::Sequence);
  for (const auto& item : parsed) {
    if (!item.IsScalar()) fail(source, fmt::format("__metadata__ \"{}\" = \"{}\" is not a list of values", key, value));
    seq.push_back(YAML::Node(item.Scalar()));
  }
  return seq;
}

// model.* metadata -> config, or nullopt if there is none.
std::optional<SnnModelConfig> parse_model_metadata(const std::map<std::string, std::string>& metadata,
                                                   std::string_view source) {
  YAML::Node model(YAML::NodeType::Map);
  bool any = false;
  for (const auto& [key, value] : metadata) {
    if (!key.starts_with(kModelPrefix)) continue;
    any = true;
    model[key.substr(kModelPrefix.size())] = metadata_node(value, key, source);
  }
  if (!any) return std::nullopt;
  // Files written before the leaky output existed carry no output_decay: they were trained and
  // flown with the paper's memoryless readout, not with today's default.
  if (metadata.count(std::string(kModelPrefix) + "output_decay") == 0) model["output_decay"] = 0.0;
  YAML::Node root(YAML::NodeType::Map);
  root["model"] = model;
  try {
    return config::from_yaml<ModelSection>(root, "__metadata__").model;
  } catch (const config::ConfigError& e) {
    fail(source, e.what());
  }
}

SnnModelConfig resolve_model(const SafetensorsView& view, std::string_view source, const SnnModelConfig* expected,
                             bool* from_metadata) {
  const auto meta = parse_model_metadata(view.metadata, source);
  if (from_metadata != nullptr) *from_metadata = meta.has_value();
  if (meta && expected != nullptr) {
    if (const auto diff = first_difference(*expected, *meta)) {
      fail(source, fmt::format("model config differs from the expected one (model.{}, expected vs file)", *diff));
    }
  }
  if (meta) return *meta;
  return expected != nullptr ? *expected : SnnModelConfig{};
}

std::uint64_t metadata_u64(const SafetensorsView& view, const std::string& key, std::string_view source) {
  const auto it = view.metadata.find(key);
  if (it == view.metadata.end()) fail(source, fmt::format("missing __metadata__ \"{}\"", key));
  std::uint64_t v = 0;
  const char* b = it->second.data();
  const char* e = b + it->second.size();
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e) {
    fail(source, fmt::format("__metadata__ \"{}\" = \"{}\" is not a non-negative integer", key, it->second));
  }
  return v;
}

void require_format(const SafetensorsView& view, std::string_view format, std::string_view source) {
  const auto it = view.metadata.find("format");
  if (it == view.metadata.end() || it->second != format) {
    fail(source, fmt::format("not a {} file (__metadata__ \"format\" is {})", format,
                             it == view.metadata.end() ? std::string("missing") : "\"" + it->second + "\""));
  }
}

}  // namespace

YAML::Node written_model(const SnnModelConfig& model) {
  YAML::Node n = config::YamlWriter::to_node(model);
  // Options at their "off" value are left out, so such a file is what it was before they existed.
  if (model.command_limit_mps.isZero(0.0)) n.remove("command_limit_mps");
  if (model.prime_steps == 0) n.remove("prime_steps");
  return n;
}

std::map<std::string, std::string> model_metadata(const SnnModelConfig& model) {
  std::map<std::string, std::string> out;
  for (const auto& kv : written_model(model)) {
    out.emplace(std::string(kModelPrefix) + kv.first.as<std::string>(), emit(kv.second));
  }
  return out;
}

std::vector<std::uint8_t> encode_weights(const SnnModelConfig& model, const SnnParams<float>& params,
                                         std::map<std::string, std::string> extra_metadata) {
  if (!params.matches(model)) throw std::invalid_argument("encode_weights: parameters do not fit the model config");
  std::vector<F32Tensor> tensors;
  append_tensors(tensors, "", params);
  auto meta = model_metadata(model);
  meta["format"] = std::string(kWeightsFormat);
  meta.merge(extra_metadata);
  return serialize_safetensors(std::move(tensors), meta);
}

SnnWeights decode_weights(std::span<const std::uint8_t> bytes, std::string_view source, const SnnModelConfig* expected) {
  const SafetensorsView view = parse(bytes, source);
  // A file that names another format (a gradient has the same eight tensors) is not weights; a
  // file that names none (torch's save_file) is read as weights.
  if (view.metadata.count("format") > 0) require_format(view, kWeightsFormat, source);
  SnnWeights w;
  w.model = resolve_model(view, source, expected, &w.model_from_metadata);
  reject_unexpected(view, names_with_prefix(""), source);
  w.params = read_params(view, "", w.model, source);
  w.metadata = view.metadata;
  return w;
}

void save_weights(const std::filesystem::path& path, const SnnModelConfig& model, const SnnParams<float>& params) {
  const auto bytes = encode_weights(model, params);
  write_file_atomic(path, bytes);
}

SnnWeights load_weights(const std::filesystem::path& path, const SnnModelConfig* expected) {
  std::vector<std::uint8_t> bytes;
  try {
    bytes = read_file_bytes(path);
  } catch (const std::runtime_error& e) {
    throw CheckpointError(e.what());
  }
  return decode_weights(bytes, path.string(), expected);
}

SnnTrainingCheckpoint make_training_checkpoint(const SnnTrainer<float>& trainer) {
  SnnTrainingCheckpoint c;
  c.model = trainer.config().model;
  c.params = trainer.params();
  c.optimiser = trainer.optimiser_state();
  c.episodes = trainer.episodes();
  c.training_config = training_config_text(trainer.config().training);
  return c;
}

std::string training_config_text(const SnnTrainingConfig& training) {
  YAML::Emitter e;
  e << YAML::Flow << config::YamlWriter::to_node(training);
  return e.c_str();
}

std::string current_training_config_text(const std::string& recorded) {
  if (recorded.empty()) return recorded;
  try {
    return training_config_text(config::from_yaml<SnnTrainingConfig>(YAML::Load(recorded), "checkpoint"));
  } catch (const std::exception&) {
    return recorded;  // an unknown key or bad YAML: it differs from any config of this build
  }
}

std::vector<std::uint8_t> encode_training_checkpoint(const SnnTrainingCheckpoint& c) {
  if (!c.params.matches(c.model) || !c.optimiser.exp_avg.matches(c.model) || !c.optimiser.exp_avg_sq.matches(c.model)) {
    throw std::invalid_argument("encode_training_checkpoint: tensors do not fit the model config");
  }
  std::vector<F32Tensor> tensors;
  append_tensors(tensors, "", c.params);
  append_tensors(tensors, kExpAvgPrefix, c.optimiser.exp_avg);
  append_tensors(tensors, kExpAvgSqPrefix, c.optimiser.exp_avg_sq);
  auto meta = model_metadata(c.model);
  meta["format"] = std::string(kTrainingFormat);
  meta["adam.step"] = std::to_string(c.optimiser.step);
  meta["train.episodes"] = std::to_string(c.episodes);
  meta["training"] = c.training_config;
  for (const auto& [key, value] : c.run_state) {
    if (!key.starts_with(kRunStatePrefix) || key.size() == kRunStatePrefix.size()) {
      throw std::invalid_argument(fmt::format("encode_training_checkpoint: run-state key '{}' must start with '{}'", key,
                                              kRunStatePrefix));
    }
    meta[key] = value;
  }
  return serialize_safetensors(std::move(tensors), meta);
}

SnnTrainingCheckpoint decode_training_checkpoint(std::span<const std::uint8_t> bytes, std::string_view source) {
  const SafetensorsView view = parse(bytes, source);
  require_format(view, kTrainingFormat, source);
  SnnTrainingCheckpoint c;
  c.model = resolve_model(view, source, nullptr, nullptr);
  std::set<std::string> allowed = names_with_prefix("");
  allowed.merge(names_with_prefix(kExpAvgPrefix));
  allowed.merge(names_with_prefix(kExpAvgSqPrefix));
  reject_unexpected(view, allowed, source);
  c.params = read_params(view, "", c.model, source);
  c.optimiser.exp_avg = read_params(view, kExpAvgPrefix, c.model, source);
  c.optimiser.exp_avg_sq = read_params(view, kExpAvgSqPrefix, c.model, source);
  bool negative = false;
  SnnParams<float>::for_each([&](std::string_view, const auto& v) { negative = negative || (v.array() < 0.0F).any(); },
                             c.optimiser.exp_avg_sq);
  if (negative) fail(source, "adam.exp_avg_sq holds a negative value");
  c.optimiser.step = metadata_u64(view, "adam.step", source);
  c.episodes = metadata_u64(view, "train.episodes", source);
  if (const auto it = view.metadata.find("training"); it != view.metadata.end()) c.training_config = it->second;
  for (const auto& [key, value] : view.metadata) {
    if (key.starts_with(kRunStatePrefix)) c.run_state[key] = value;
  }
  return c;
}

void save_training_checkpoint(const std::filesystem::path& path, const SnnTrainer<float>& trainer,
                              std::map<std::string, std::string> run_state) {
  SnnTrainingCheckpoint c = make_training_checkpoint(trainer);
  c.run_state = std::move(run_state);
  write_file_atomic(path, encode_training_checkpoint(c));
}

SnnTrainingCheckpoint load_training_checkpoint(const std::filesystem::path& path) {
  std::vector<std::uint8_t> bytes;
  try {
    bytes = read_file_bytes(path);
  } catch (const std::runtime_error& e) {
    throw CheckpointError(e.what());
  }
  return decode_training_checkpoint(bytes, path.string());
}

void restore_training_checkpoint(SnnTrainer<float>& trainer, const SnnTrainingCheckpoint& c) {
  if (const auto diff = first_difference(trainer.config().model, c.model)) {
    throw CheckpointError(fmt::format("training checkpoint was written for another model (model.{}, trainer vs file)", *diff));
  }
  try {
    trainer.restore(c.params, c.optimiser, c.episodes);
  } catch (const std::invalid_argument& e) {
    throw CheckpointError(e.what());
  }
}

std::vector<std::uint8_t> encode_gradient(const SnnModelConfig& model, const SnnParams<float>& grad,
                                          const SnnLoss<float>& loss) {
  std::vector<F32Tensor> tensors;
  append_tensors(tensors, "", grad);
  auto meta = model_metadata(model);
  meta["format"] = std::string(kGradientFormat);
  meta["loss.total"] = fmt::format("{}", loss.total);
  meta["loss.bc"] = fmt::format("{}", loss.bc);
  meta["loss.jerk"] = fmt::format("{}", loss.jerk);
  meta["loss.rate"] = fmt::format("{}", loss.rate);
  meta["rbar"] = fmt::format("{}", loss.rbar);
  return serialize_safetensors(std::move(tensors), meta);
}

}  // namespace spikeservo::snn
