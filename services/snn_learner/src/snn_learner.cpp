#include "spikeservo/snn_learner/snn_learner.hpp"

#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace spikeservo::learner {

namespace {

// Stream tag of the initial weights (common/initial_pose.hpp and the planner hold the others).
constexpr std::uint64_t kSeedStreamWeights = 102;

nlohmann::json vec3(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

std::string rng_text(const std::array<std::uint64_t, 4>& s) { return fmt::format("{:016x} {:016x} {:016x} {:016x}", s[0], s[1], s[2], s[3]); }

std::array<std::uint64_t, 4> parse_rng(const std::string& text) {
  std::array<std::uint64_t, 4> s{};
  std::istringstream in(text);
  for (auto& w : s) {
    if (!(in >> std::hex >> w)) throw std::runtime_error("checkpoint: run.rng is malformed: '" + text + "'");
  }
  return s;
}

std::uint64_t run_u64(const std::map<std::string, std::string>& run, const std::string& key) {
  const auto it = run.find(key);
  if (it == run.end()) throw std::runtime_error("checkpoint: " + key + " is missing (not written by snn_learner?)");
  try {
    std::size_t used = 0;
    const std::uint64_t v = std::stoull(it->second, &used);
    if (used == it->second.size()) return v;
  } catch (const std::exception&) {
  }
  throw std::runtime_error("checkpoint: " + key + " is not a whole number: '" + it->second + "'");
}

}  // namespace

nlohmann::json EpisodeRecord::to_json() const {
  nlohmann::json j;
  j["index"] = index;
  j["attempt"] = attempt;
  j["episode_id"] = episode_id;
  j["seed"] = seed;
  j["p0"] = vec3(p0_W);
  j["num_steps"] = num_steps;
  j["snn_steps"] = snn_steps;
  j["steps_completed"] = steps_completed;
  j["outcome"] = outcome;
  j["trained"] = trained;
  if (!dropped.empty()) j["dropped"] = dropped;
  if (trained) {
    j["loss"] = {{"total", loss.total}, {"bc", loss.bc}, {"jerk", loss.jerk}, {"rate", loss.rate}};
    j["mean_rate"] = loss.rbar;
    j["warmup_steps"] = loss.warmup_steps;
  }
  if (outcome != "lost") {  // without physics's status there is no final position
    j["final_error_m"] = final_error_m;
    j["final_error"] = vec3(final_error_W);
  }
  j["marker_lost_fraction"] = marker_lost_fraction;
  j["missed_deadlines"] = missed_deadlines;
  j["weights_version"] = weights_version;
  j["time_s"] = {{"episode", wall_time_s}, {"physics", physics_time_s}, {"camera", camera_time_s}, {"train", train_time_s}};
  return j;
}

std::filesystem::path resolve_run_dir(const LearnerConfig& config) {
  if (!config.run_dir.empty()) return config.run_dir;
  if (const char* env = std::getenv("SPIKESERVO_RUN_DIR"); env != nullptr && *env != '\0') return env;
  return "run";
}

SnnLearner::SnnLearner(const LearnerConfig& config, const TaskConfig& task)
    : config_(config),
      task_(task),
      run_dir_(resolve_run_dir(config)),
      trainer_(config.snn, snn::SnnParams<float>::pytorch_default(config.snn.model, derive_seed(config.seed, kSeedStreamWeights))),
      planner_(config, task) {}

std::string SnnLearner::plan_identity() const {
  const auto& c = config_.curriculum;
  const auto& d = config_.dagger;
  return fmt::format("seed {}, {} episodes, curriculum {}->{} over {}, dagger beta {} per {} from {}", config_.seed,
                     config_.episodes, c.start_steps, c.end_steps, c.ramp_episodes, d.beta, to_string(d.mode),
                     d.start_episode);
}

std::filesystem::path SnnLearner::published_path(std::uint32_t version) const {
  return checkpoint_dir() / fmt::format("published-v{:06d}.safetensors", version);
}

void SnnLearner::start_fresh() {
  const auto state = checkpoint_dir() / "training_state.safetensors";
  if (std::filesystem::exists(state)) {
    throw std::runtime_error(fmt::format("{} already holds a training run: continue it with --resume, or choose another "
                                         "run directory",
                                         run_dir_.string()));
  }
  std::filesystem::create_directories(checkpoint_dir());
  log_.open(log_path(), std::ios::out | std::ios::trunc);
  if (!log_) throw std::runtime_error("cannot write " + log_path().string());
}

void SnnLearner::resume() {
  const auto path = checkpoint_dir() / "training_state.safetensors";
  if (!std::filesystem::exists(path)) {
    throw std::runtime_error(fmt::format("--resume: no checkpoint at {}", path.string()));
  }
  const snn::SnnTrainingCheckpoint c = snn::load_training_checkpoint(path);
  const auto plan = c.run_state.find("run.plan");
  if (plan == c.run_state.end() || plan->second != plan_identity()) {
    throw std::runtime_error(fmt::format("--resume: {} was written by a run with another plan ({}); this run has {}",
                                         path.string(), plan == c.run_state.end() ? "none recorded" : plan->second,
                                         plan_identity()));
  }
  const std::string training = snn::make_training_checkpoint(trainer_).training_config;
  if (c.training_config != training) {
    throw std::runtime_error(fmt::format("--resume: {} was trained with another snn.training section ({}); this run has {}",
                                         path.string(), c.training_config, training));
  }
  const auto next_index = static_cast<std::uint32_t>(run_u64(c.run_state, "run.next_index"));
  const auto rng = parse_rng(c.run_state.at("run.rng"));
  const auto version = static_cast<std::uint32_t>(run_u64(c.run_state, "run.weights_version"));
  const auto handled = static_cast<std::uint32_t>(run_u64(c.run_state, "run.handled"));
  const auto dropped = static_cast<std::uint32_t>(run_u64(c.run_state, "run.dropped"));
  if (version > 0 && !std::filesystem::exists(published_path(version))) {
    throw std::runtime_error("--resume: " + published_path(version).string() + " is missing");
  }
  snn::restore_training_checkpoint(trainer_, c);  // throws, trainer untouched, if the model differs
  planner_.restore(next_index, rng);
  version_ = version;
  handled_ = handled;
  dropped_ = dropped;
  current_.reset();

  // Lines of episodes after the checkpoint are re-run, so they go; the file is replaced whole.
  std::vector<std::string> kept;
  {
    std::ifstream in(log_path());
    std::string line;
    while (std::getline(in, line)) {
      const auto j = nlohmann::json::parse(line, nullptr, false);
      if (!j.is_discarded() && j.contains("index") && j["index"].get<std::uint32_t>() < next_index) kept.push_back(line);
    }
  }
  std::string text;
  for (const auto& l : kept) text += l + "\n";
  snn::write_file_atomic(log_path(), {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()});
  log_.open(log_path(), std::ios::out | std::ios::app);
  if (!log_) throw std::runtime_error("cannot write " + log_path().string());
  spdlog::info("resumed {} at episode {} of {} ({} trained, weights version {}, {} log lines kept)", run_dir_.string(),
               next_index, config_.episodes, trainer_.episodes(), version_, kept.size());
}

const EpisodePlan& SnnLearner::plan() {
  if (!current_) {
    if (planner_.next_index() >= config_.episodes) throw std::logic_error("SnnLearner::plan: the run is done");
    current_ = planner_.next();
    attempt_ = 1;
  }
  return *current_;
}

Verdict SnnLearner::finish_attempt(const std::optional<EpisodeStatus>& status, const EpisodeRecorder& recorder,
                                   std::uint32_t episode_id) {
  const EpisodePlan& p = plan();
  record_ = EpisodeRecord{};
  record_.index = p.index;
  record_.attempt = attempt_;
  record_.episode_id = episode_id;
  record_.seed = p.seed;
  record_.p0_W = p.pose.p_W;
  record_.num_steps = p.num_steps;
  record_.snn_steps = p.snn_steps;
  record_.weights_version = version_;

  auto drop = [&](std::string why, bool retry) {
    ++dropped_;
    const bool again = retry && attempt_ < config_.max_attempts;
    if (retry && !again) why += fmt::format("; skipped after {} attempts", attempt_);
    record_.dropped = why;
    write_record();
    spdlog::warn("episode {} (index {}, attempt {}) not trained: {}", episode_id, p.index, attempt_, why);
    if (again) {
      ++attempt_;
      return Verdict::Retry;
    }
    ++handled_;
    current_.reset();
    return Verdict::Skip;
  };

  if (!status) {
    record_.outcome = "lost";
    return drop("no EpisodeStatus(FINISHED) from physics in time", true);
  }
  const std::uint32_t n = status->steps_completed;
  record_.outcome = std::string(to_string(status->outcome));
  record_.steps_completed = n;
  record_.missed_deadlines = status->missed_deadlines;
  record_.wall_time_s = status->wall_time_s;
  record_.physics_time_s = status->physics_time_s;
  record_.final_error_W = status->final_p_W - task_.target_W;
  record_.final_error_m = record_.final_error_W.norm();
  record_.marker_lost_fraction = recorder.marker_lost_fraction(n);
  record_.camera_time_s = recorder.camera_time_s(n);

  switch (status->outcome) {
    case EpisodeOutcome::Rejected:
      throw std::runtime_error(fmt::format("physics rejected episode {} (index {}): {}", episode_id, p.index, status->reason));
    case EpisodeOutcome::Aborted:
    case EpisodeOutcome::SourceLost:
    case EpisodeOutcome::None:
      return drop(fmt::format("{}: {}", record_.outcome, status->reason), true);
    case EpisodeOutcome::Crashed:
    case EpisodeOutcome::OutOfBounds:
      if (!config_.train_on_failed_episodes) {
        return drop(fmt::format("{} ({}) and train_on_failed_episodes is false", record_.outcome, status->reason), false);
      }
      break;
    case EpisodeOutcome::Completed:
      break;
  }
  if (const auto gap = recorder.missing(n)) return drop(*gap, true);
  if (n < 2) return drop(fmt::format("only {} step(s) flew: nothing to learn from", n), false);

  const auto t0 = std::chrono::steady_clock::now();
  record_.loss = trainer_.train_episode(recorder.observations(n), recorder.targets(n));
  record_.train_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  record_.trained = true;
  write_record();
  ++handled_;
  current_.reset();
  return Verdict::Train;
}

bool SnnLearner::publish_due() const {
  return !current_ && trainer_.episodes() != published_episodes_ && (handled_ % config_.publish_every == 0 || done());
}
bool SnnLearner::checkpoint_due() const { return !current_ && (handled_ % config_.checkpoint_every == 0 || done()); }

SnnWeightsUpdate SnnLearner::publish() {
  ++version_;
  published_episodes_ = trainer_.episodes();
  std::vector<std::uint8_t> blob =
      snn::encode_weights(config_.snn.model, trainer_.params(), {{"run.episodes_trained", std::to_string(trainer_.episodes())}});
  try {
    std::filesystem::create_directories(checkpoint_dir());
    snn::write_file_atomic(published_path(version_), blob);
  } catch (const std::exception& e) {
    throw_write_failure("write the weights to publish", e);
  }
  return snn::make_weights_packet(std::move(blob), version_, static_cast<std::uint32_t>(trainer_.episodes()),
                                  fmt::format("snn_learner seed {} after {} episodes", config_.seed, trainer_.episodes()));
}

SnnWeightsUpdate SnnLearner::announce() {
  if (version_ == 0) return publish();
  std::vector<std::uint8_t> blob = snn::read_file_bytes(published_path(version_));
  const auto w = snn::decode_weights(blob, published_path(version_).string(), &config_.snn.model);
  const auto episodes = w.metadata.count("run.episodes_trained") ? std::stoul(w.metadata.at("run.episodes_trained")) : 0;
  published_episodes_ = episodes;
  return snn::make_weights_packet(std::move(blob), version_, static_cast<std::uint32_t>(episodes),
                                  fmt::format("snn_learner seed {} (re-announced)", config_.seed));
}

void SnnLearner::checkpoint() {
  if (current_) throw std::logic_error("SnnLearner::checkpoint during an attempt");
  // Each file is written whole to a temporary and renamed (write_file_atomic), so a failure (a
  // full disk) leaves the previous checkpoint in place. The log goes first: a checkpoint never
  // counts an episode whose log line did not reach the disk (an ofstream that failed once
  // drops every later line silently, so its state is checked here).
  try {
    std::filesystem::create_directories(checkpoint_dir());
    if (log_.is_open() && !log_.flush()) {
      throw std::runtime_error(fmt::format("{}: write failed: {}", log_path().string(), std::strerror(errno)));
    }
    snn::save_training_checkpoint(checkpoint_dir() / "training_state.safetensors", trainer_,
                                  {{"run.plan", plan_identity()},
                                   {"run.next_index", std::to_string(planner_.next_index())},
                                   {"run.rng", rng_text(planner_.rng_state())},
                                   {"run.weights_version", std::to_string(version_)},
                                   {"run.handled", std::to_string(handled_)},
                                   {"run.dropped", std::to_string(dropped_)}});
    snn::save_weights(checkpoint_dir() / "latest.safetensors", config_.snn.model, trainer_.params());
  } catch (const std::exception& e) {
    throw_write_failure("checkpoint", e);
  }
  // Only the published version the checkpoint names is needed on resume.
  for (const auto& e : std::filesystem::directory_iterator(checkpoint_dir())) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("published-v") && e.path() != published_path(version_)) {
      std::error_code ec;
      std::filesystem::remove(e.path(), ec);
    }
  }
}

void SnnLearner::throw_write_failure(std::string_view what, const std::exception& e) const {
  throw std::runtime_error(fmt::format("cannot {} after {} episodes: {}; {} still holds the previous checkpoint "
                                       "(continue with --resume once there is room)",
                                       what, handled_, e.what(), checkpoint_dir().string()));
}

void SnnLearner::write_record() {
  if (log_.is_open()) log_ << record_.to_json().dump() << '\n';
}

}  // namespace spikeservo::learner
