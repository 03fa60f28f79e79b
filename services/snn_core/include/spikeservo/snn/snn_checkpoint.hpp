#pragma once
// SNN checkpoints in safetensors. A weights file holds exactly the eight tensors of the PyTorch
// state_dict (fc1.weight [64, 6], fc1.bias, ln.weight, ln.bias, fc2.weight [128, 64], fc2.bias,
// readout.weight [3, 128], readout.bias), F32, [out, in] row-major, with the model config in
// __metadata__ as "model.<key>" strings; torch's load_state_dict reads it as it is, and we read
// theirs. A training checkpoint adds Adam's moments (adam.exp_avg.<name>, adam.exp_avg_sq.<name>),
// the Adam step and the episode counter.
//
// Decoding validates everything before returning, so a corrupt file never leaves a half-loaded
// model behind: callers replace their model only with a successfully decoded one.

#include "spikeservo/snn/adam.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn/snn_params.hpp"
#include "spikeservo/snn/snn_trainer.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace spikeservo::snn {

// Every checkpoint problem; the message starts with the source (file name or "<buffer>").
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::string_view kWeightsFormat = "spikeservo-snn-weights";
inline constexpr std::string_view kTrainingFormat = "spikeservo-snn-training";
inline constexpr std::string_view kGradientFormat = "spikeservo-snn-gradient";

struct SnnWeights {
  SnnModelConfig model;
  SnnParams<float> params;
  bool model_from_metadata = false;  // false: the file had no model.* metadata (e.g. from torch)
  std::map<std::string, std::string> metadata;
};

// The model config as __metadata__ entries ("model.v_th" -> "0.3").
std::map<std::string, std::string> model_metadata(const SnnModelConfig& model);
// The model config as it is written down, in the config's key order (model_metadata, the exported
// C header): every key, except a zero command_limit_mps, which is what a file without the key
// means (it predates the option), so such a model is written as before, byte for byte.
YAML::Node written_model(const SnnModelConfig& model);

std::vector<std::uint8_t> encode_weights(const SnnModelConfig& model, const SnnParams<float>& params,
                                         std::map<std::string, std::string> extra_metadata = {});
// With `expected`: a file whose model.* metadata differs from it is rejected, and a file without
// model metadata is read with it. Without: the file's metadata, else the defaults. Shapes must
// match the resulting config; unknown tensors, other dtypes and non-finite values are rejected.
SnnWeights decode_weights(std::span<const std::uint8_t> bytes, std::string_view source = "<buffer>",
                          const SnnModelConfig* expected = nullptr);
void save_weights(const std::filesystem::path& path, const SnnModelConfig& model, const SnnParams<float>& params);
SnnWeights load_weights(const std::filesystem::path& path, const SnnModelConfig* expected = nullptr);

struct SnnTrainingCheckpoint {
  SnnModelConfig model;
  SnnParams<float> params;
  AdamState<float> optimiser;
  std::uint64_t episodes = 0;
  std::string training_config;  // the training section it was written with, as YAML (a record)
  // The trainer's driver's own resumable state (the learner's RNG, weights version, ...). Keys
  // must start with "run."; they are stored in __metadata__ and read back verbatim.
  std::map<std::string, std::string> run_state;
};

SnnTrainingCheckpoint make_training_checkpoint(const SnnTrainer<float>& trainer);

// A training section as SnnTrainingCheckpoint::training_config records it (YAML, flow style).
std::string training_config_text(const SnnTrainingConfig& training);
// `recorded` read back and written again with this build's keys, so that a checkpoint written
// before a key existed compares equal to a run that leaves it at its default. That is right only
// while a new key's default reproduces what older builds did (the rate decay's is "off"). Text
// that does not parse as a training section (or is empty) comes back unchanged.
std::string current_training_config_text(const std::string& recorded);
std::vector<std::uint8_t> encode_training_checkpoint(const SnnTrainingCheckpoint& ckpt);
SnnTrainingCheckpoint decode_training_checkpoint(std::span<const std::uint8_t> bytes, std::string_view source = "<buffer>");
void save_training_checkpoint(const std::filesystem::path& path, const SnnTrainer<float>& trainer,
                              std::map<std::string, std::string> run_state = {});
SnnTrainingCheckpoint load_training_checkpoint(const std::filesystem::path& path);
// Resumes `trainer` from `ckpt`; throws CheckpointError (trainer untouched) if the model differs.
void restore_training_checkpoint(SnnTrainer<float>& trainer, const SnnTrainingCheckpoint& ckpt);

// The gradient of the episode loss per parameter, under the tensor names, with the losses in
// __metadata__: loss.total, loss.bc, loss.jerk, loss.rate, rbar (what `spikeservo-snn replay
// --grad-out` writes).
std::vector<std::uint8_t> encode_gradient(const SnnModelConfig& model, const SnnParams<float>& grad,
                                          const SnnLoss<float>& loss);

}  // namespace spikeservo::snn
