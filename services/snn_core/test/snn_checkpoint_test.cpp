// safetensors checkpoints: PyTorch-compatible layout, bit-exact round trips, exact training
// resume, atomic writes, and a clear error for every kind of malformed file.
#include "snn_test_support.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo/snn/snn_trainer.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

namespace spikeservo::snn {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

Bytes make_file(const std::string& header, const Bytes& data, std::uint64_t declared = 0) {
  Bytes out(8);
  const std::uint64_t n = declared != 0 ? declared : header.size();
  for (int k = 0; k < 8; ++k) out[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(n >> (8 * k));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data.begin(), data.end());
  return out;
}

struct Parts {
  nlohmann::ordered_json header;
  Bytes data;
};

// Splits an encoded file so a test can damage the header and re-assemble it.
Parts split(const Bytes& file) {
  std::uint64_t n = 0;
  for (int k = 7; k >= 0; --k) n = (n << 8) | file[static_cast<std::size_t>(k)];
  Parts p;
  p.header = nlohmann::ordered_json::parse(std::string(file.begin() + 8, file.begin() + 8 + static_cast<std::ptrdiff_t>(n)));
  p.data.assign(file.begin() + 8 + static_cast<std::ptrdiff_t>(n), file.end());
  return p;
}

Bytes join(const Parts& p) { return make_file(p.header.dump(), p.data); }

class TempDir {
 public:
  TempDir() {
    std::string t = (fs::temp_directory_path() / "snn-ckpt-test-XXXXXX").string();
    path_ = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

const SnnModelConfig kModel{};

Bytes good_weights() { return encode_weights(kModel, SnnParams<float>::pytorch_default(kModel, 1)); }

// Expects decode_weights to fail with a message that contains every one of `needles`.
void expect_rejected(const Bytes& file, std::initializer_list<std::string_view> needles, const SnnModelConfig* expected = nullptr) {
  try {
    (void)decode_weights(file, "W.safetensors", expected);
    ADD_FAILURE() << "accepted a malformed file (expected: " << *needles.begin() << ")";
  } catch (const CheckpointError& e) {
    const std::string msg = e.what();
    EXPECT_TRUE(msg.starts_with("W.safetensors: ")) << msg;
    for (const auto n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

TEST(SnnCheckpoint, WeightsUseTorchNamesShapesAndRowMajorF32) {
  const auto p = SnnParams<float>::pytorch_default(kModel, 3);
  const Bytes file = encode_weights(kModel, p);
  const SafetensorsView v = parse_safetensors(file);
  const std::map<std::string, std::vector<std::uint64_t>> want{
      {"fc1.weight", {64, 6}}, {"fc1.bias", {64}},       {"ln.weight", {64}},          {"ln.bias", {64}},
      {"fc2.weight", {128, 64}}, {"fc2.bias", {128}},   {"readout.weight", {3, 128}}, {"readout.bias", {3}}};
  ASSERT_EQ(v.tensors.size(), want.size());
  for (const auto& [name, shape] : want) {
    ASSERT_TRUE(v.tensors.contains(name)) << name;
    EXPECT_EQ(v.tensors.at(name).dtype, "F32");
    EXPECT_EQ(v.tensors.at(name).shape, shape) << name;
  }
  // [out, in] row-major: element (r, c) of fc2.weight is at r * 64 + c.
  const auto bytes = v.bytes_of(v.tensors.at("fc2.weight"));
  float x;
  std::memcpy(&x, bytes.data() + (5 * 64 + 7) * sizeof(float), sizeof x);
  EXPECT_EQ(x, p.fc2_weight(5, 7));
  EXPECT_EQ(v.metadata.at("model.v_th"), "0.3");
  EXPECT_EQ(v.metadata.at("model.neurons"), "128");
  EXPECT_EQ(v.metadata.at("model.v_max_mps"), "[0.35, 0.35, 0.25]");
  EXPECT_EQ(v.metadata.at("format"), "spikeservo-snn-weights");
  std::uint64_t n = 0;
  for (int k = 7; k >= 0; --k) n = (n << 8) | file[static_cast<std::size_t>(k)];
  EXPECT_EQ(n % 8, 0U) << "header padded to 8 bytes";
}

TEST(SnnCheckpoint, RoundTripIsBitExact) {
  auto p = SnnParams<float>::pytorch_default(kModel, 4);
  p.fc1_bias[0] = -0.0F;
  p.fc2_bias[1] = std::numeric_limits<float>::denorm_min();
  p.readout_bias[2] = std::numeric_limits<float>::max();
  const Bytes file = encode_weights(kModel, p);
  const SnnWeights w = decode_weights(file);
  EXPECT_TRUE(w.params == p);
  EXPECT_TRUE(w.model_from_metadata);
  EXPECT_FALSE(first_difference(w.model, kModel).has_value());
  EXPECT_EQ(encode_weights(w.model, w.params), file) << "re-encoding gives the same bytes";

  SnnModelConfig other = testing::small_model(9, 33);
  other.v_th = 0.25;
  other.v_max_mps = {0.5, 0.4, 0.3};
  const auto q = SnnParams<float>::pytorch_default(other, 5);
  const SnnWeights w2 = decode_weights(encode_weights(other, q));
  EXPECT_TRUE(w2.params == q);
  EXPECT_FALSE(first_difference(w2.model, other).has_value());
}

// A command limit travels with the weights; without one (the default) the file is written as
// before the option existed, byte for byte, so older files and today's unclipped ones are alike.
TEST(SnnCheckpoint, ACommandLimitRoundTripsAndNoLimitIsWrittenAsAFileWithoutTheKey) {
  SnnModelConfig limited = kModel;
  limited.v_max_mps = {0.5, 0.5, 0.35};
  limited.command_limit_mps = {0.35, 0.35, 0.25};
  const auto p = SnnParams<float>::pytorch_default(limited, 8);
  const Bytes file = encode_weights(limited, p);
  const SnnWeights w = decode_weights(file);
  EXPECT_EQ(w.model.command_limit_mps, limited.command_limit_mps);
  EXPECT_FALSE(first_difference(w.model, limited).has_value());
  EXPECT_TRUE(split(file).header["__metadata__"].contains("model.command_limit_mps"));
  const Parts plain = split(encode_weights(kModel, p));
  EXPECT_FALSE(plain.header["__metadata__"].contains("model.command_limit_mps"));
  EXPECT_EQ(decode_weights(join(plain)).model.command_limit_mps, Eigen::Vector3d::Zero());
  SnnModelConfig clipped_only = kModel;
  clipped_only.command_limit_mps = limited.command_limit_mps;
  try {
    (void)decode_weights(join(plain), "plain.safetensors", &clipped_only);
    FAIL() << "weights trained without the clip must not fly on a clipped model unnoticed";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("command_limit_mps"), std::string::npos) << e.what();
  }
}

// A primed start travels with the weights as the limit does: an unprimed file is written as before.
TEST(SnnCheckpoint, APrimedStartRoundTripsAndAnUnprimedFileHasNoKey) {
  SnnModelConfig primed = kModel;
  primed.prime_steps = 50;
  const auto p = SnnParams<float>::pytorch_default(primed, 8);
  const Bytes file = encode_weights(primed, p);
  EXPECT_EQ(decode_weights(file).model.prime_steps, 50);
  EXPECT_EQ(split(file).header["__metadata__"]["model.prime_steps"], "50");
  const Parts plain = split(encode_weights(kModel, p));
  EXPECT_FALSE(plain.header["__metadata__"].contains("model.prime_steps"));
  EXPECT_EQ(decode_weights(join(plain)).model.prime_steps, 0);
  try {
    (void)decode_weights(join(plain), "plain.safetensors", &primed);
    FAIL() << "weights trained from rest must not fly primed unnoticed";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("prime_steps"), std::string::npos) << e.what();
  }
}

TEST(SnnCheckpoint, ReadsAFileWithoutMetadataInAnyTensorOrder) {
  // What torch + safetensors.torch.save_file(state_dict) produces: no __metadata__, tensors laid
  // out in its own order.
  const auto p = SnnParams<float>::pytorch_default(kModel, 6);
  const Parts ours = split(encode_weights(kModel, p));
  nlohmann::ordered_json header;
  Bytes data;
  for (const std::string name : {"readout.bias", "fc2.weight", "ln.bias", "fc1.weight", "readout.weight", "ln.weight",
                                 "fc1.bias", "fc2.bias"}) {
    const auto& e = ours.header[name];
    const auto b = e["data_offsets"][0].get<std::size_t>(), en = e["data_offsets"][1].get<std::size_t>();
    header[name] = {{"dtype", "F32"}, {"shape", e["shape"]}, {"data_offsets", {data.size(), data.size() + en - b}}};
    data.insert(data.end(), ours.data.begin() + static_cast<std::ptrdiff_t>(b), ours.data.begin() + static_cast<std::ptrdiff_t>(en));
  }
  const SnnWeights w = decode_weights(make_file(header.dump(), data));
  EXPECT_FALSE(w.model_from_metadata);
  EXPECT_TRUE(w.params == p);
}

TEST(SnnCheckpoint, AFileFromBeforeTheLeakyOutputIsReadAsThePapersMemorylessReadout) {
  Parts p = split(good_weights());
  ASSERT_TRUE(p.header["__metadata__"].contains("model.output_decay"));
  p.header["__metadata__"].erase("model.output_decay");
  p.header["__metadata__"].erase("model.output_stages");
  const Bytes old_file = join(p);
  const SnnWeights w = decode_weights(old_file, "old.safetensors");
  EXPECT_DOUBLE_EQ(w.model.output_decay, 0.0) << "not today's default";
  const SnnModelConfig leaky;  // the default: a leaky output
  ASSERT_GT(leaky.output_decay, 0.0);
  try {
    (void)decode_weights(old_file, "old.safetensors", &leaky);
    FAIL() << "an old memoryless file must not fly on a leaky model";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("output_decay"), std::string::npos) << e.what();
  }
}

TEST(SnnCheckpoint, ARecordedTrainingSectionFromBeforeTheRateDecayReadsAsTheDefaultsOfItsNewKeys) {
  SnnTrainingConfig now;
  now.optimiser.lr = 1e-3;
  const std::string text = training_config_text(now);
  // What a build without the decay's keys recorded for the same section.
  YAML::Node old = YAML::Load(text);
  for (const char* key : {"lr_decay_start_episode", "lr_decay_episodes", "lr_final"}) {
    ASSERT_TRUE(old["optimiser"][key].IsDefined()) << key;
    old["optimiser"].remove(key);
  }
  YAML::Emitter e;
  e << YAML::Flow << old;
  const std::string recorded = e.c_str();
  ASSERT_NE(recorded, text);
  EXPECT_EQ(current_training_config_text(recorded), text);
  // A section that differs still differs, and one this build cannot read comes back unchanged.
  SnnTrainingConfig decaying = now;
  decaying.optimiser.lr_decay_episodes = 100;
  EXPECT_NE(current_training_config_text(training_config_text(decaying)), text);
  YAML::Node old_other = YAML::Load(recorded);
  old_other["optimiser"]["lr"] = 2e-3;
  YAML::Emitter e2;
  e2 << YAML::Flow << old_other;
  EXPECT_NE(current_training_config_text(e2.c_str()), text) << "an older section with another rate";
  EXPECT_EQ(current_training_config_text("{optimiser: {lr: 0.001, momentum: 0.9}}"), "{optimiser: {lr: 0.001, momentum: 0.9}}");
  EXPECT_EQ(current_training_config_text(""), "");
}

TEST(SnnCheckpoint, EveryMalformedFileIsRejectedWithAClearError) {
  const Bytes good = good_weights();
  expect_rejected(Bytes(good.begin(), good.begin() + 5), {"shorter than the 8-byte header length"});
  expect_rejected(make_file("", {}), {"header length is 0"});
  expect_rejected(make_file("{}", {}, 1'000'000), {"header length 1000000 exceeds", "truncated"});
  expect_rejected(make_file("{}", {}, 200'000'000), {"100 MB"});
  expect_rejected(Bytes(good.begin(), good.end() - 10), {"run past", "data section"});  // truncated data
  expect_rejected(make_file("[1, 2]", {}), {"does not start with '{'"});
  expect_rejected(make_file("{\"fc1.weight\": {\"dtype\": \"F32\",", {}), {"not valid JSON"});
  expect_rejected(make_file("{\"a\": {\"dtype\": \"F32\", \"shape\": [1], \"data_offsets\": [0, 4]}, "
                            "\"a\": {\"dtype\": \"F32\", \"shape\": [1], \"data_offsets\": [0, 4]}}",
                            Bytes(4)),
                  {"\"a\" twice"});
  expect_rejected(make_file("{\"\xff\": 1}", {}), {"not valid JSON"});

  const auto damaged = [&](auto&& edit) {
    Parts p = split(good);
    edit(p);
    return join(p);
  };
  expect_rejected(damaged([](Parts& p) { p.header["fc1.bias"]["dtype"] = "F64"; }), {"fc1.bias", "needs 512 bytes"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.bias"]["dtype"] = "Q7"; }), {"fc1.bias", "unknown dtype \"Q7\""});
  expect_rejected(damaged([](Parts& p) {
                    p.header["fc1.bias"]["dtype"] = "I32";  // same size, wrong type
                  }),
                  {"fc1.bias", "dtype I32, expected F32"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.weight"]["shape"] = {6, 64}; }),
                  {"fc1.weight", "shape [6, 64], expected [64, 6]"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.weight"]["shape"] = {64, 5}; }), {"fc1.weight", "needs 1280 bytes"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.weight"]["shape"] = {64, -6}; }), {"non-negative integer"});
  expect_rejected(damaged([](Parts& p) {
                    p.header["readout.weight"]["data_offsets"] = {p.data.size() - 4, p.data.size() + 1532};
                  }),
                  {"readout.weight", "run past"});
  expect_rejected(damaged([](Parts& p) {
                    auto& o = p.header["fc1.weight"]["data_offsets"];  // slide it onto fc1.bias
                    o = {o[0].get<std::uint64_t>() - 4, o[1].get<std::uint64_t>() - 4};
                  }),
                  {"overlap"});
  expect_rejected(damaged([](Parts& p) { p.data.insert(p.data.end(), {0, 0, 0, 0}); }), {"4 bytes after the last tensor"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.weight"]["data_offsets"] = {8, 4}; }), {"end before they begin"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.weight"]["data_offsets"] = {0}; }), {"[begin, end]"});
  expect_rejected(damaged([](Parts& p) { p.header["fc1.weight"]["extra"] = 1; }), {"unknown field \"extra\""});
  expect_rejected(damaged([](Parts& p) { p.header["__metadata__"]["format"] = 3; }), {"__metadata__ \"format\" is not a string"});
  expect_rejected(damaged([](Parts& p) {
                    // Drop ln.bias and the bytes it covered (the last tensor in name order is readout.weight).
                    const auto b = p.header["ln.bias"]["data_offsets"][0].get<std::uint64_t>();
                    p.header.erase("ln.bias");
                    for (auto& [name, e] : p.header.items()) {
                      if (name == "__metadata__") continue;
                      auto& o = e["data_offsets"];
                      if (o[0].get<std::uint64_t>() > b) o = {o[0].get<std::uint64_t>() - 256, o[1].get<std::uint64_t>() - 256};
                    }
                    p.data.erase(p.data.begin() + static_cast<std::ptrdiff_t>(b), p.data.begin() + static_cast<std::ptrdiff_t>(b + 256));
                  }),
                  {"missing tensor \"ln.bias\""});
  expect_rejected(damaged([](Parts& p) {
                    p.header["extra.weight"] = {{"dtype", "F32"}, {"shape", {1}}, {"data_offsets", {p.data.size(), p.data.size() + 4}}};
                    p.data.insert(p.data.end(), {0, 0, 0, 0});
                  }),
                  {"unexpected tensor \"extra.weight\""});
  expect_rejected(damaged([](Parts& p) { p.header["__metadata__"]["model.neurons"] = "lots"; }), {"model.neurons"});
  expect_rejected(damaged([](Parts& p) { p.header["__metadata__"]["model.v_thresh"] = "0.3"; }), {"unknown key", "v_thresh"});
  expect_rejected(damaged([](Parts& p) { p.header["__metadata__"]["model.v_th"] = "-5"; }), {"v_reset", "below v_th"});
  // The metadata says 64 neurons: every shape is then checked against that.
  expect_rejected(damaged([](Parts& p) { p.header["__metadata__"]["model.neurons"] = "64"; }),
                  {"fc2.weight", "expected [64, 64]", "model.neurons=64"});

  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    Parts p = split(good);
    const auto off = p.header["fc2.weight"]["data_offsets"][0].get<std::size_t>() + (2 * 64 + 3) * sizeof(float);
    std::memcpy(p.data.data() + off, &bad, sizeof bad);
    expect_rejected(join(p), {"fc2.weight", "non-finite", "[2, 3]"});
  }

  SnnModelConfig expected;
  expected.v_th = 0.5;
  expect_rejected(good, {"differs from the expected", "v_th: 0.5 vs 0.3"}, &expected);
}

TEST(SnnCheckpoint, AFailedLoadLeavesTheCurrentModelUntouched) {
  TempDir dir;
  const fs::path file = dir.path() / "w.safetensors";
  const auto p = SnnParams<float>::pytorch_default(kModel, 7);
  save_weights(file, kModel, p);
  SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(kModel, load_weights(file).params));
  Bytes corrupt = read_file_bytes(file);
  corrupt.resize(corrupt.size() / 2);
  write_file_atomic(file, corrupt);
  // The service pattern: decode first, swap only on success.
  EXPECT_THROW(
      {
        const auto w = load_weights(file);
        policy.set_model(std::make_shared<const SnnModel<float>>(w.model, w.params));
      },
      CheckpointError);
  EXPECT_TRUE(policy.model().params() == p);
  try {
    (void)load_weights(dir.path() / "missing.safetensors");
    ADD_FAILURE();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.safetensors: no such file"), std::string::npos) << e.what();
  }
}

TEST(SnnCheckpoint, WritesAreAtomicAndLeaveNoTemporaryFiles) {
  TempDir dir;
  const fs::path file = dir.path() / "w.safetensors";
  save_weights(file, kModel, SnnParams<float>::pytorch_default(kModel, 1));
  const auto second = SnnParams<float>::pytorch_default(kModel, 2);
  save_weights(file, kModel, second);
  EXPECT_TRUE(load_weights(file).params == second);
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1U) << "the temporary file was renamed, not left behind";
  EXPECT_THROW(save_weights(dir.path() / "no" / "such" / "dir.safetensors", kModel, second), std::runtime_error);
  EXPECT_TRUE(load_weights(file).params == second);
}

TEST(SnnCheckpoint, TrainingResumesExactly) {
  SnnConfig cfg;
  cfg.training.optimiser.lr = 1e-3;
  Rng rng(3);
  std::vector<SnnBptt<float>::ObsSeq> episodes;
  for (int k = 0; k < 5; ++k) episodes.push_back(testing::servo_obs<float>(rng, 80));

  SnnTrainer<float> a(cfg, SnnParams<float>::pytorch_default(cfg.model, 1));
  for (int k = 0; k < 3; ++k) a.train_episode(episodes[k], testing::servo_expert<float>(episodes[k]));
  SnnTrainingCheckpoint written = make_training_checkpoint(a);
  written.run_state = {{"run.rng", "1 2 3 4"}, {"run.weights_version", "12"}};
  const Bytes ckpt = encode_training_checkpoint(written);
  for (int k = 3; k < 5; ++k) a.train_episode(episodes[k], testing::servo_expert<float>(episodes[k]));

  SnnTrainer<float> b(cfg, SnnParams<float>::pytorch_default(cfg.model, 99));
  const SnnTrainingCheckpoint c = decode_training_checkpoint(ckpt, "train.safetensors");
  EXPECT_EQ(c.episodes, 3U);
  EXPECT_EQ(c.optimiser.step, 3U);
  EXPECT_EQ(c.run_state, written.run_state);
  restore_training_checkpoint(b, c);
  for (int k = 3; k < 5; ++k) b.train_episode(episodes[k], testing::servo_expert<float>(episodes[k]));
  EXPECT_TRUE(a.params() == b.params());
  EXPECT_TRUE(a.optimiser_state().exp_avg == b.optimiser_state().exp_avg);
  EXPECT_TRUE(a.optimiser_state().exp_avg_sq == b.optimiser_state().exp_avg_sq);
  EXPECT_EQ(b.episodes(), 5U);

  // The weights part of a training checkpoint is not a weights file (extra tensors), and vice versa.
  EXPECT_THROW((void)decode_weights(ckpt), CheckpointError);
  EXPECT_THROW((void)decode_training_checkpoint(good_weights()), CheckpointError);
}

TEST(SnnCheckpoint, AGradientFileIsNotAcceptedAsWeights) {
  SnnConfig cfg;
  cfg.model = testing::small_model();
  const auto grad = encode_gradient(cfg.model, SnnParams<float>::zeros(cfg.model), SnnLoss<float>{});
  try {
    (void)decode_weights(grad, "g.safetensors");
    FAIL() << "a gradient decoded as weights";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("not a spikeservo-snn-weights file"), std::string::npos) << e.what();
  }
}

TEST(SnnCheckpoint, RunStateKeysOutsideTheRunNamespaceAreRefused) {
  SnnConfig cfg;
  cfg.model = testing::small_model();
  SnnTrainer<float> t(cfg, SnnParams<float>::pytorch_default(cfg.model, 1));
  SnnTrainingCheckpoint c = make_training_checkpoint(t);
  c.run_state = {{"train.episodes", "99"}};  // would shadow a built-in key
  EXPECT_THROW((void)encode_training_checkpoint(c), std::invalid_argument);
}

TEST(SnnCheckpoint, RestoringAnotherModelsCheckpointLeavesTheTrainerUntouched) {
  SnnConfig small;
  small.model = testing::small_model(8, 16);
  SnnTrainer<float> other(small, SnnParams<float>::pytorch_default(small.model, 1));
  const SnnTrainingCheckpoint c = decode_training_checkpoint(encode_training_checkpoint(make_training_checkpoint(other)));
  SnnTrainer<float> t(SnnConfig{}, SnnParams<float>::pytorch_default(kModel, 2));
  const auto before = t.params();
  EXPECT_THROW(restore_training_checkpoint(t, c), CheckpointError);
  EXPECT_TRUE(t.params() == before);

  Parts p = split(encode_training_checkpoint(make_training_checkpoint(t)));
  p.header["__metadata__"]["adam.step"] = "12x";
  EXPECT_THROW((void)decode_training_checkpoint(join(p)), CheckpointError);
}

}  // namespace
}  // namespace spikeservo::snn
