#include "spikeservo/snn_inference/snn_inference.hpp"

#include "spikeservo/common/paths.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <vector>

namespace spikeservo::snn_inference {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

class TempDir {
 public:
  TempDir() {
    std::string t = (fs::temp_directory_path() / "snn-inference-test-XXXXXX").string();
    path_ = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

snn::SnnModelConfig small_model() {
  snn::SnnModelConfig m;
  m.proj_hidden = 5;
  m.neurons = 7;
  return m;
}

SnnInferenceConfig small_config() {
  SnnInferenceConfig c;
  c.model = small_model();
  return c;
}

// PyTorch's initialisation with a stronger hidden layer, so the neurons spike within a few
// control steps and the LIF state visibly shapes the commands.
snn::SnnParams<float> params(std::uint64_t seed) {
  auto p = snn::SnnParams<float>::pytorch_default(small_model(), seed);
  p.fc2_weight *= 6.0F;
  p.fc2_bias.array() += 0.5F;
  p.readout_weight *= 4.0F;
  return p;
}

SnnWeightsUpdate packet(std::uint64_t seed, std::uint32_t version) {
  return snn::make_weights_packet(snn::encode_weights(small_model(), params(seed)), version, 10 * version, "test");
}

fs::path write_weights(const TempDir& dir, std::uint64_t seed, const std::string& name = "w.safetensors") {
  const fs::path path = dir.path() / name;
  snn::save_weights(path, small_model(), params(seed));
  return path;
}

// A smooth, deterministic observation sequence; `phase` makes another one.
FeatureVector features(std::uint32_t episode, std::uint32_t step, double phase = 0.0, std::uint32_t version = 0) {
  FeatureVector f;
  f.episode_id = episode;
  f.step = step;
  f.episode.snn_weights_version = version;
  const double t = static_cast<double>(step) / 10.0 + phase;
  f.o = {1.0F,
         static_cast<float>(0.6 * std::sin(t)),
         static_cast<float>(0.4 * std::cos(1.3 * t)),
         static_cast<float>(0.2 + 0.1 * std::sin(0.7 * t)),
         static_cast<float>(0.1 * std::cos(t)),
         static_cast<float>(-0.1 * std::sin(t))};
  f.visible = true;
  return f;
}

using Commands = std::vector<VelocityCommand>;

// Steps `n` Features of `episode` from `first_step`; every step must be answered.
Commands fly(SnnInference& inf, std::uint32_t episode, std::uint32_t n, std::uint32_t first_step = 0, double phase = 0.0) {
  Commands out;
  for (std::uint32_t k = first_step; k < first_step + n; ++k) {
    const auto a = inf.step(features(episode, k, phase));
    EXPECT_TRUE(a.has_value()) << "episode " << episode << " step " << k << " was not answered";
    if (a) out.push_back(a->command);
  }
  return out;
}

// Bit-identical velocities (not just close).
bool identical(const Commands& a, const Commands& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (std::memcmp(a[k].v_W.data(), b[k].v_W.data(), 3 * sizeof(double)) != 0) return false;
  }
  return true;
}

// A fresh instance flying the file weights of `seed` (a reference run).
Commands reference(const TempDir& dir, std::uint64_t seed, std::uint32_t episode, std::uint32_t n,
                   std::uint32_t first_step = 0, double phase = 0.0) {
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, seed, "ref-" + std::to_string(seed) + ".safetensors"));
  return fly(inf, episode, n, first_step, phase);
}

std::string load_error(const fs::path& path, const SnnInferenceConfig& cfg = small_config()) {
  SnnInference inf(cfg);
  try {
    inf.load_file(path);
  } catch (const config::ConfigError& e) {
    EXPECT_FALSE(inf.has_weights());
    return e.what();
  }
  return "";
}

TEST(SnnInferenceConfig, ShippedFileIsValidAndExpectsThePaperModel) {
  const auto cfg = config::load_file<SnnInferenceConfig>(config_dir() / "snn_inference.yaml");
  EXPECT_EQ(cfg.model.neurons, 128);
  EXPECT_EQ(cfg.model.internal_steps, 8);
  EXPECT_TRUE(cfg.weights_file.empty());
}

TEST(SnnInferenceConfig, AnInvalidModelIsAConfigErrorNamingTheKey) {
  SnnInferenceConfig c = small_config();
  c.model.neurons = 0;
  try {
    SnnInference inf(c);
    FAIL() << "accepted model.neurons = 0";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("model.neurons"));
  }
}

TEST(SnnInference, ABadWeightsFileIsOneClearConfigErrorNamingTheFile) {
  TempDir dir;
  const fs::path garbage = dir.path() / "garbage.safetensors";
  std::ofstream(garbage) << "this is not a safetensors file\n";
  EXPECT_THAT(load_error(garbage), HasSubstr(garbage.string()));
  EXPECT_THAT(load_error(dir.path() / "missing.safetensors"), HasSubstr("missing.safetensors"));

  // Weights for another model are rejected, naming the key that differs.
  const fs::path other = dir.path() / "other.safetensors";
  snn::SnnModelConfig m9 = small_model();
  m9.neurons = 9;
  snn::save_weights(other, m9, snn::SnnParams<float>::pytorch_default(m9, 1));
  const std::string msg = load_error(other);
  EXPECT_THAT(msg, HasSubstr("neurons"));
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
}

TEST(SnnInference, WithoutWeightsNothingIsAnswered) {
  SnnInference inf(small_config());
  EXPECT_FALSE(inf.has_weights());
  EXPECT_FALSE(inf.step(features(1, 0)).has_value());
  EXPECT_FALSE(inf.step(features(1, 1)).has_value());
  EXPECT_FALSE(inf.active().has_value());
}

TEST(SnnInference, AnswersEveryFeaturesWithAnSnnCommandForTheSameStepAndItsTelemetry) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  ASSERT_TRUE(inf.active().has_value());
  EXPECT_EQ(inf.active()->version, 0U);
  std::uint32_t spikes = 0;
  for (std::uint32_t k = 0; k < 30; ++k) {
    const auto a = inf.step(features(42, k));
    ASSERT_TRUE(a.has_value());
    EXPECT_EQ(a->command.episode_id, 42U);
    EXPECT_EQ(a->command.step, k);
    EXPECT_EQ(a->command.source, CommandSource::Snn);
    EXPECT_EQ(a->command.yaw_rate_radps, 0.0);
    const auto& t = a->telemetry;
    EXPECT_EQ(t.episode_id, 42U);
    EXPECT_EQ(t.step, k);
    EXPECT_EQ(t.weights_version, 0U);
    const auto& m = inf.config().model;
    EXPECT_FLOAT_EQ(t.mean_rate, static_cast<float>(t.spike_count) / static_cast<float>(m.internal_steps * m.neurons));
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(static_cast<double>(t.v_cmd[static_cast<std::size_t>(j)]), a->command.v_W[j]);
      EXPECT_LE(std::abs(a->command.v_W[j]), m.v_max_mps[j]);
    }
    EXPECT_GE(t.compute_time_s, 0.0);
    EXPECT_LT(t.compute_time_s, 1.0);
    spikes += t.spike_count;
  }
  EXPECT_GT(spikes, 0U) << "the test weights should make the hidden layer spike";
}

TEST(SnnInference, AnswersWhenTheMarkerIsNotVisibleAndWhenTheFeaturesAreInvalid) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  FeatureVector lost = features(1, 0);
  lost.visible = false;
  lost.frames_since_seen = 12;
  EXPECT_TRUE(inf.step(lost).has_value());
  FeatureVector invalid;
  invalid.episode_id = 1;
  invalid.step = 1;
  invalid.valid = false;  // every feature 0
  const auto a = inf.step(invalid);
  ASSERT_TRUE(a.has_value());
  EXPECT_TRUE(a->command.v_W.allFinite());
  EXPECT_EQ(a->command.step, 1U);
}

TEST(SnnInference, AnObservationOutsideTheCameraRangeIsFlownClampedAndTheEpisodeStaysFinite) {
  TempDir dir;
  SnnInference hostile(small_config()), camera(small_config());
  hostile.load_file(write_weights(dir, 3));
  camera.load_file(write_weights(dir, 3));
  Commands a, b;
  for (std::uint32_t k = 0; k < 40; ++k) {
    FeatureVector fa = features(9, k), fb = features(9, k);
    if (k == 10) {
      fa.o = {std::numeric_limits<float>::max(), std::numeric_limits<float>::quiet_NaN(), -1e30F,
              std::numeric_limits<float>::infinity(), 5.0F, -std::numeric_limits<float>::infinity()};
      fb.o = {1.0F, 0.0F, -1.0F, 0.0F, 1.0F, 0.0F};  // what the camera would have sent
    }
    const auto ra = hostile.step(fa), rb = camera.step(fb);
    ASSERT_TRUE(ra && rb);
    ASSERT_TRUE(ra->command.v_W.allFinite()) << "step " << k;
    ASSERT_TRUE(std::isfinite(ra->telemetry.mean_rate)) << "step " << k;
    a.push_back(ra->command);
    b.push_back(rb->command);
  }
  EXPECT_TRUE(identical(a, b)) << "non-finite components count as 0, the others clamped";
  EXPECT_EQ(hostile.out_of_range_observations(), 1U);
  EXPECT_EQ(camera.out_of_range_observations(), 0U);
}

TEST(SnnInference, TheSameWeightsAndFeaturesGiveBitIdenticalCommands) {
  TempDir dir;
  const Commands a = reference(dir, 3, 7, 200);
  const Commands b = reference(dir, 3, 7, 200);
  EXPECT_TRUE(identical(a, b));
  EXPECT_FALSE(identical(a, reference(dir, 4, 7, 200))) << "other weights must fly differently";
}

TEST(SnnInference, TheHiddenStateIsResetAtANewEpisode) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  fly(inf, 1, 50, 0, 1.7);
  // Another id: same commands as a fresh instance.
  EXPECT_TRUE(identical(fly(inf, 2, 40), reference(dir, 3, 2, 40)));
  // Another id that starts mid-way (a late joiner): a boundary too.
  fly(inf, 2, 20, 40);
  EXPECT_TRUE(identical(fly(inf, 3, 40, 7), reference(dir, 3, 3, 40, 7)));
}

TEST(SnnInference, AStepZeroReRunOfTheSameIdResets) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  const Commands first = fly(inf, 5, 40);
  EXPECT_TRUE(identical(fly(inf, 5, 40), first)) << "step 0 of the same id again must start afresh";
}

TEST(SnnInference, ANewIdOrAStepZeroIsOneBoundaryAndNothingElseIs) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  std::vector<std::uint32_t> boundaries;
  inf.set_hooks({[&](std::uint32_t id) { boundaries.push_back(id); }, {}});
  fly(inf, 8, 30);
  ASSERT_EQ(boundaries, (std::vector<std::uint32_t>{8}));
  fly(inf, 9, 30);
  EXPECT_EQ(boundaries, (std::vector<std::uint32_t>{8, 9}));
  fly(inf, 9, 30);  // a re-run of 9: its step 0 is a boundary
  EXPECT_EQ(boundaries, (std::vector<std::uint32_t>{8, 9, 9}));
  fly(inf, 9, 30, 30);  // the rest of it is not
  EXPECT_EQ(boundaries, (std::vector<std::uint32_t>{8, 9, 9}));
}

TEST(SnnInference, BadPacketsAreRejectedWithAClearMessageAndTheOldWeightsKeepFlying) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  fly(inf, 1, 10);

  SnnWeightsUpdate flipped = packet(4, 5);
  flipped.blob[flipped.blob.size() / 2] ^= 0x10;
  std::vector<std::string> messages;  // every rejection must be one log line
  OfferResult r = inf.offer(flipped);
  messages.push_back(r.message);
  EXPECT_EQ(r.outcome, OfferOutcome::Rejected);
  EXPECT_THAT(r.message, HasSubstr("rejected SnnWeights version 5: CRC-32 mismatch"));

  snn::SnnModelConfig m9 = small_model();
  m9.neurons = 9;
  const SnnWeightsUpdate other_model =
      snn::make_weights_packet(snn::encode_weights(m9, snn::SnnParams<float>::pytorch_default(m9, 1)), 6, 0, "");
  r = inf.offer(other_model);
  messages.push_back(r.message);
  EXPECT_EQ(r.outcome, OfferOutcome::Rejected);
  EXPECT_THAT(r.message, HasSubstr("rejected SnnWeights version 6"));
  EXPECT_THAT(r.message, HasSubstr("neurons"));

  // Right metadata, wrong tensor shapes (a file written without model metadata, e.g. by torch).
  auto p9 = snn::SnnParams<float>::pytorch_default(m9, 1);
  std::vector<snn::F32Tensor> tensors;
  snn::SnnParams<float>::for_each(
      [&](std::string_view name, const auto& t) {
        std::vector<std::uint64_t> shape{static_cast<std::uint64_t>(t.rows())};
        if (t.cols() > 1) shape.push_back(static_cast<std::uint64_t>(t.cols()));
        tensors.push_back({std::string(name), shape, std::vector<float>(static_cast<std::size_t>(t.size()), 0.1F)});
      },
      p9);
  const SnnWeightsUpdate wrong_shapes = snn::make_weights_packet(snn::serialize_safetensors(tensors, {}), 7, 0, "");
  r = inf.offer(wrong_shapes);
  messages.push_back(r.message);
  EXPECT_EQ(r.outcome, OfferOutcome::Rejected);
  EXPECT_THAT(r.message, HasSubstr("rejected SnnWeights version 7"));
  EXPECT_THAT(r.message, HasSubstr("shape"));

  SnnWeightsUpdate zero = packet(4, 0);
  r = inf.offer(zero);
  messages.push_back(r.message);
  EXPECT_EQ(r.outcome, OfferOutcome::Rejected);
  EXPECT_THAT(r.message, HasSubstr("version 0"));

  ASSERT_EQ(messages.size(), 4U);
  for (const auto& line : messages) EXPECT_EQ(line.find('\n'), std::string::npos) << line;
  EXPECT_FALSE(inf.pending().has_value());

  // After a boundary the file weights still fly, exactly as a fresh instance flies them.
  EXPECT_TRUE(identical(fly(inf, 2, 40), reference(dir, 3, 2, 40)));
  EXPECT_EQ(inf.active()->version, 0U);
}

TEST(SnnInference, AGoodPacketIsPendingAndFliesOnlyFromTheNextEpisodeBoundary) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  std::vector<std::pair<std::uint32_t, std::uint32_t>> swaps;  // (episode, version)
  inf.set_hooks({{}, [&](std::uint32_t ep, const WeightsInfo& w) { swaps.emplace_back(ep, w.version); }});

  Commands ep1 = fly(inf, 1, 20);
  const OfferResult r = inf.offer(packet(4, 5));
  EXPECT_EQ(r.outcome, OfferOutcome::Pending);
  EXPECT_THAT(r.message, HasSubstr("accepted SnnWeights version 5"));
  ASSERT_TRUE(inf.pending().has_value());
  EXPECT_EQ(inf.pending()->version, 5U);
  // The rest of episode 1 flies the old weights, its state untouched.
  const Commands rest = fly(inf, 1, 20, 20);
  ep1.insert(ep1.end(), rest.begin(), rest.end());
  EXPECT_TRUE(identical(ep1, reference(dir, 3, 1, 40)));
  EXPECT_TRUE(swaps.empty());
  EXPECT_EQ(inf.step(features(1, 40))->telemetry.weights_version, 0U);

  // Episode 2 flies version 5 from its first step, as a fresh instance with those weights.
  inf.begin_episode(2);
  EXPECT_EQ(swaps, (std::vector<std::pair<std::uint32_t, std::uint32_t>>{{2, 5}}));
  EXPECT_FALSE(inf.pending().has_value());
  EXPECT_EQ(inf.active()->version, 5U);
  const auto a = inf.step(features(2, 0));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->telemetry.weights_version, 5U);
  Commands ep2{a->command};
  const Commands more = fly(inf, 2, 39, 1);
  ep2.insert(ep2.end(), more.begin(), more.end());
  EXPECT_TRUE(identical(ep2, reference(dir, 4, 2, 40)));
}

TEST(SnnInference, WeightsOfferedWhileWaitingForAnyAreFlownFromTheNextBoundary) {
  SnnInference inf(small_config());
  EXPECT_FALSE(inf.step(features(1, 0)).has_value());
  EXPECT_EQ(inf.offer(packet(4, 1)).outcome, OfferOutcome::Pending);
  EXPECT_FALSE(inf.step(features(1, 1)).has_value()) << "not mid-episode";
  const auto a = inf.step(features(2, 0));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->telemetry.weights_version, 1U);
}

TEST(SnnInference, WeightsOfferedFromTheBoundaryHookFlyThatEpisode) {
  TempDir dir;
  SnnInference inf(small_config());
  inf.load_file(write_weights(dir, 3));
  fly(inf, 1, 10);
  bool offered = false;
  inf.set_hooks({[&](std::uint32_t) {
                   if (!offered) offered = inf.offer(packet(4, 2)).outcome == OfferOutcome::Pending;
                 },
                 {}});
  // Features of a new episode without any EpisodeRequest: the hook runs before the swap.
  const Commands ep2 = fly(inf, 2, 40);
  EXPECT_TRUE(offered);
  EXPECT_EQ(inf.active()->version, 2U);
  EXPECT_TRUE(identical(ep2, reference(dir, 4, 2, 40)));
}

TEST(SnnInference, ADuplicateOfTheActiveOrPendingWeightsIsIgnored) {
  SnnInference inf(small_config());
  const SnnWeightsUpdate v3 = packet(4, 3);
  EXPECT_EQ(inf.offer(v3).outcome, OfferOutcome::Pending);
  const OfferResult again = inf.offer(v3);
  EXPECT_EQ(again.outcome, OfferOutcome::Duplicate);
  EXPECT_THAT(again.message, HasSubstr("already the newest"));
  inf.begin_episode(1);
  EXPECT_EQ(inf.active()->version, 3U);
  const OfferResult replay = inf.offer(v3);  // a latched replay after a rematch
  EXPECT_EQ(replay.outcome, OfferOutcome::Duplicate);
  EXPECT_THAT(replay.message, HasSubstr("already flying"));
  EXPECT_FALSE(inf.pending().has_value());

  // A newer set replaces a pending one; only the last flies.
  EXPECT_EQ(inf.offer(packet(5, 4)).outcome, OfferOutcome::Pending);
  const OfferResult v5 = inf.offer(packet(6, 5));
  EXPECT_EQ(v5.outcome, OfferOutcome::Pending);
  EXPECT_THAT(v5.message, HasSubstr("replaces pending version 4"));
  inf.begin_episode(2);
  EXPECT_EQ(inf.active()->version, 5U);
  // An older set announced again (a learner re-announcing what its next plans are pinned to)
  // is already kept: nothing changes, and the newest stays the newest.
  const OfferResult older = inf.offer(v3);
  EXPECT_EQ(older.outcome, OfferOutcome::Duplicate);
  EXPECT_THAT(older.message, HasSubstr("already kept"));
  EXPECT_FALSE(inf.pending().has_value());
  inf.begin_episode(3, 3);
  EXPECT_EQ(inf.active()->version, 3U) << "still there for an episode pinned to it";
  inf.begin_episode(4);
  EXPECT_EQ(inf.active()->version, 5U) << "the newest again for an episode that names none";
}

TEST(SnnInference, TheActiveWeightsAnnouncedAgainWithdrawAPendingNewerSet) {
  // A learner restarted from a checkpoint that names version 3 re-announces 3; version 4, sent
  // just before it died, must not fly the re-run episode.
  SnnInference inf(small_config());
  const SnnWeightsUpdate v3 = packet(4, 3);
  ASSERT_EQ(inf.offer(v3).outcome, OfferOutcome::Pending);
  inf.begin_episode(1);
  ASSERT_EQ(inf.offer(packet(5, 4)).outcome, OfferOutcome::Pending);
  const OfferResult r = inf.offer(v3);
  EXPECT_EQ(r.outcome, OfferOutcome::Withdrawn);
  EXPECT_THAT(r.message, HasSubstr("withdrew pending version 4"));
  EXPECT_FALSE(inf.pending().has_value());
  inf.begin_episode(2);
  EXPECT_EQ(inf.active()->version, 3U);
}

TEST(SnnInference, AnEpisodeThatNamesAVersionFliesItWhateverArrivedSince) {
  // Two workers in flight: episode 1 planned with version 2, episode 2 with version 3, and
  // version 3 arrived before episode 1's first Features.
  TempDir dir;
  SnnInference inf(small_config());
  ASSERT_EQ(inf.offer(packet(4, 2)).outcome, OfferOutcome::Pending);
  ASSERT_EQ(inf.offer(packet(5, 3)).outcome, OfferOutcome::Pending);
  Commands ep1;
  for (std::uint32_t k = 0; k < 30; ++k) {
    const auto a = inf.step(features(1, k, 0.0, 2));
    ASSERT_TRUE(a.has_value());
    EXPECT_EQ(a->telemetry.weights_version, 2U);
    ep1.push_back(a->command);
  }
  EXPECT_TRUE(identical(ep1, reference(dir, 4, 1, 30)));
  const auto b = inf.step(features(2, 0, 0.0, 3));
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->telemetry.weights_version, 3U);
  // Version 0: the newest received.
  const auto c = inf.step(features(3, 0));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->telemetry.weights_version, 3U);
  // And back to version 2 for a re-run of episode 1: still kept.
  const auto d = inf.step(features(1, 0, 0.0, 2));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->telemetry.weights_version, 2U);
  EXPECT_FALSE(inf.missing());
}

TEST(SnnInference, AnEpisodeNamingAVersionItDoesNotHaveIsNotAnsweredAndSaysWhy) {
  SnnInferenceConfig cfg = small_config();
  cfg.weights_kept = 2;
  SnnInference inf(cfg);
  for (std::uint32_t v = 1; v <= 3; ++v) ASSERT_EQ(inf.offer(packet(3 + v, v)).outcome, OfferOutcome::Pending);
  EXPECT_FALSE(inf.step(features(1, 0, 0.0, 1)).has_value()) << "version 1 was dropped: only the last 2 are kept";
  ASSERT_TRUE(inf.missing());
  EXPECT_THAT(*inf.missing(), HasSubstr("episode 1 flies SnnWeights version 1, which this snn_inference does not have (it has 2, 3)"));
  EXPECT_FALSE(inf.step(features(1, 1, 0.0, 1)).has_value()) << "the whole episode";
  const auto a = inf.step(features(2, 0, 0.0, 2));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->telemetry.weights_version, 2U);
  EXPECT_FALSE(inf.missing());
}

TEST(SnnInference, AVersionPublishedAgainWithOtherContentsReplacesTheKeptOne) {
  TempDir dir;
  SnnInference inf(small_config());
  ASSERT_EQ(inf.offer(packet(4, 2)).outcome, OfferOutcome::Pending);
  ASSERT_EQ(inf.offer(packet(6, 2)).outcome, OfferOutcome::Pending) << "same number, another CRC";
  Commands ep;
  for (std::uint32_t k = 0; k < 30; ++k) ep.push_back(inf.step(features(1, k, 0.0, 2))->command);
  EXPECT_TRUE(identical(ep, reference(dir, 6, 1, 30)));
}

}  // namespace
}  // namespace spikeservo::snn_inference
