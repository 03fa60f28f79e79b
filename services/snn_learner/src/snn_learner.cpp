#include "spikeservo/snn_learner/snn_learner.hpp"

#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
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
    j["lr"] = learning_rate;
  }
  if (outcome != "lost") {  // without physics's status there is no final position
    j["final_error_m"] = final_error_m;
    j["final_error"] = vec3(final_error_W);
  }
  j["marker_lost_fraction"] = marker_lost_fraction;
  j["missed_deadlines"] = missed_deadlines;
  j["weights_version"] = weights_version;
  if (!worker.empty()) j["worker"] = worker;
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
      planner_(config, task),
      scheduler_(config.workers, 0, config.episodes, 0) {}

std::string SnnLearner::plan_identity() const {
  const auto& c = config_.curriculum;
  const auto& d = config_.dagger;
  // One worker writes what runs before workers existed wrote, so their checkpoints still resume.
  const std::string workers = config_.workers == 1 ? std::string() : fmt::format(", {} workers", config_.workers);
  return fmt::format("seed {}, {} episodes, curriculum {}->{} over {}, dagger beta {} per {} from {}{}", config_.seed,
                     config_.episodes, c.start_steps, c.end_steps, c.ramp_episodes, d.beta, to_string(d.mode),
                     d.start_episode, workers);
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
  const std::string training = snn::training_config_text(trainer_.config().training);
  if (snn::current_training_config_text(c.training_config) != training) {
    throw std::runtime_error(fmt::format("--resume: {} was trained with another snn.training section ({}); this run has {}",
                                         path.string(), c.training_config, training));
  }
  const auto next_index = static_cast<std::uint32_t>(run_u64(c.run_state, "run.next_index"));
  const auto rng = parse_rng(c.run_state.at("run.rng"));
  const auto version = static_cast<std::uint32_t>(run_u64(c.run_state, "run.weights_version"));
  const auto handled = static_cast<std::uint32_t>(run_u64(c.run_state, "run.handled"));
  const auto dropped = static_cast<std::uint32_t>(run_u64(c.run_state, "run.dropped"));
  std::vector<std::uint32_t> recent;
  if (const auto it = c.run_state.find("run.recent_versions"); it != c.run_state.end()) {
    std::istringstream in(it->second);
    for (std::uint32_t v = 0; in >> v;) recent.push_back(v);
  }
  std::uint32_t announced = version;  // checkpoints from before workers: plan 0 flew version 1, long handled
  if (c.run_state.count("run.announced_version") != 0) {
    announced = static_cast<std::uint32_t>(run_u64(c.run_state, "run.announced_version"));
  }
  std::vector<std::uint32_t> pinned = recent;
  if (next_index < config_.workers) pinned.push_back(announced);  // plans below `workers` fly it
  for (const std::uint32_t v : pinned) {
    if (v > 0 && !std::filesystem::exists(published_path(v))) {
      throw std::runtime_error("--resume: " + published_path(v).string() + " is missing (a plan is pinned to it)");
    }
  }
  if (version > 0 && !std::filesystem::exists(published_path(version))) {
    throw std::runtime_error("--resume: " + published_path(version).string() + " is missing");
  }
  snn::restore_training_checkpoint(trainer_, c);  // throws, trainer untouched, if the model differs
  planner_.restore(next_index, rng);
  version_ = version;
  handled_ = handled;
  dropped_ = dropped;
  current_.reset();
  plans_.clear();
  unsettled_ = false;
  announced_ = announced;
  scheduler_ = TrainingScheduler<Attempt>(config_.workers, next_index, config_.episodes, announced, recent);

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

void SnnLearner::settle() {
  if (!unsettled_) return;
  unsettled_ = false;
  scheduler_.handled(version_);
}

std::optional<Assignment> SnnLearner::next_assignment() {
  settle();
  auto a = scheduler_.next();
  if (a) (void)plan_at(a->index);
  return a;
}

const EpisodePlan& SnnLearner::plan_at(std::uint32_t index) {
  if (index < handled_ || index >= config_.episodes) {
    throw std::logic_error(fmt::format("SnnLearner::plan_at({}): not an open episode", index));
  }
  while (planner_.next_index() <= index) {
    const auto rng = planner_.rng_state();
    EpisodePlan p = planner_.next();
    const std::uint32_t i = p.index;
    plans_.emplace(i, Planned{std::move(p), rng, 1});
  }
  return plans_.at(index).plan;
}

std::uint32_t SnnLearner::attempt_of(std::uint32_t index) const {
  const auto it = plans_.find(index);
  return it == plans_.end() ? 1 : it->second.attempt;
}

void SnnLearner::attempt_finished(Attempt a) {
  const std::uint32_t index = a.index;
  scheduler_.finished(index, std::move(a));
}

void SnnLearner::attempt_lost(std::uint32_t index) { scheduler_.lost(index); }

std::optional<Verdict> SnnLearner::judge_next() {
  settle();
  auto r = scheduler_.ready();
  if (!r) return std::nullopt;
  const Verdict v = judge(r->second);
  if (v == Verdict::Retry) scheduler_.retry();
  return v;
}

const EpisodePlan& SnnLearner::plan() {
  if (!current_) {
    if (done()) throw std::logic_error("SnnLearner::plan: the run is done");
    current_ = next_assignment();
    if (!current_) throw std::logic_error("SnnLearner::plan: no plan is free (use next_assignment with workers)");
  }
  return plan_at(current_->index);
}

Verdict SnnLearner::finish_attempt(const std::optional<EpisodeStatus>& status, const EpisodeRecorder& recorder,
                                   std::uint32_t episode_id) {
  (void)plan();
  Attempt a{current_->index, episode_id, current_->weights_version, std::string(), status, recorder};
  current_.reset();
  attempt_finished(std::move(a));
  const auto v = judge_next();
  if (!v) throw std::logic_error("SnnLearner::finish_attempt: an earlier episode is still in flight");
  return *v;
}

Verdict SnnLearner::judge(const Attempt& a) {
  Planned& planned = plans_.at(a.index);
  const EpisodePlan& p = planned.plan;
  const std::uint32_t episode_id = a.episode_id;
  const std::optional<EpisodeStatus>& status = a.status;
  const EpisodeRecorder& recorder = a.recorder;
  record_ = EpisodeRecord{};
  record_.index = p.index;
  record_.attempt = planned.attempt;
  record_.episode_id = episode_id;
  record_.seed = p.seed;
  record_.p0_W = p.pose.p_W;
  record_.num_steps = p.num_steps;
  record_.snn_steps = p.snn_steps;
  record_.weights_version = a.weights_version;
  record_.worker = a.worker;

  const auto handled = [&] {
    ++handled_;
    unsettled_ = true;
    plans_.erase(a.index);
  };
  auto drop = [&](std::string why, bool retry) {
    ++dropped_;
    const bool again = retry && planned.attempt < config_.max_attempts;
    if (retry && !again) why += fmt::format("; skipped after {} attempts", planned.attempt);
    record_.dropped = why;
    write_record();
    spdlog::warn("episode {} (index {}, attempt {}) not trained: {}", episode_id, p.index, planned.attempt, why);
    if (again) {
      ++planned.attempt;
      return Verdict::Retry;
    }
    handled();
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
  record_.learning_rate = trainer_.next_learning_rate();
  record_.loss = trainer_.train_episode(recorder.observations(n), recorder.targets(n));
  record_.train_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  record_.trained = true;
  write_record();
  handled();
  return Verdict::Train;
}

bool SnnLearner::publish_due() const {
  return unsettled_ && trainer_.episodes() != published_episodes_ && (handled_ % config_.publish_every == 0 || done());
}
bool SnnLearner::checkpoint_due() const { return unsettled_ && (handled_ % config_.checkpoint_every == 0 || done()); }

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
  if (version_ == 0) {
    SnnWeightsUpdate w = publish();
    announced_ = version_;
    scheduler_.set_announced(announced_);
    return w;
  }
  SnnWeightsUpdate w = published(version_);
  published_episodes_ = w.episodes_trained;
  return w;
}

SnnWeightsUpdate SnnLearner::published(std::uint32_t version) const {
  std::vector<std::uint8_t> blob = snn::read_file_bytes(published_path(version));
  const auto w = snn::decode_weights(blob, published_path(version).string(), &config_.snn.model);
  const auto episodes = w.metadata.count("run.episodes_trained") ? std::stoul(w.metadata.at("run.episodes_trained")) : 0;
  return snn::make_weights_packet(std::move(blob), version, static_cast<std::uint32_t>(episodes),
                                  fmt::format("snn_learner seed {} (re-announced)", config_.seed));
}

std::vector<std::uint32_t> SnnLearner::pinnable_versions() const {
  std::vector<std::uint32_t> v = kept_versions();
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  v.erase(std::remove(v.begin(), v.end(), 0U), v.end());
  return v;
}

std::vector<SnnWeightsUpdate> SnnLearner::announcements() {
  SnnWeightsUpdate newest = announce();
  std::vector<SnnWeightsUpdate> out;
  for (const std::uint32_t v : pinnable_versions()) {
    if (v != newest.version) out.push_back(published(v));
  }
  out.push_back(std::move(newest));
  return out;
}

std::uint32_t SnnLearner::train_ready(const std::function<void(const SnnWeightsUpdate&)>& deliver,
                                      const std::function<void(const EpisodeRecord&)>& handled) {
  std::uint32_t n = 0;
  while (const auto v = judge_next()) {
    if (*v == Verdict::Retry) continue;
    std::optional<SnnWeightsUpdate> weights;
    if (publish_due()) weights = publish();
    if (checkpoint_due()) checkpoint();
    if (weights) deliver(*weights);
    ++n;
    handled(record_);
  }
  return n;
}

std::vector<std::uint32_t> SnnLearner::kept_versions() const {
  std::vector<std::uint32_t> v = scheduler_.recent_versions();
  v.push_back(version_);
  if (handled_ < config_.workers) v.push_back(announced_);  // plans below `workers` still fly it
  return v;
}

void SnnLearner::checkpoint() {
  settle();
  // The first unhandled plan is drawn again on resume from the generator state before it.
  const auto drawn = plans_.find(handled_);
  const auto rng = drawn != plans_.end() ? drawn->second.rng_before : planner_.rng_state();
  std::string recent;
  for (const std::uint32_t v : scheduler_.recent_versions()) recent += (recent.empty() ? "" : " ") + std::to_string(v);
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
                                   {"run.next_index", std::to_string(handled_)},
                                   {"run.rng", rng_text(rng)},
                                   {"run.recent_versions", recent},
                                   {"run.announced_version", std::to_string(announced_)},
                                   {"run.weights_version", std::to_string(version_)},
                                   {"run.handled", std::to_string(handled_)},
                                   {"run.dropped", std::to_string(dropped_)}});
    snn::save_weights(checkpoint_dir() / "latest.safetensors", config_.snn.model, trainer_.params());
  } catch (const std::exception& e) {
    throw_write_failure("checkpoint", e);
  }
  // Only the versions the checkpoint names (the last published and those plans can be pinned
  // to) are needed on resume.
  const auto keep = kept_versions();
  for (const auto& e : std::filesystem::directory_iterator(checkpoint_dir())) {
    const std::string name = e.path().filename().string();
    const bool kept = std::any_of(keep.begin(), keep.end(), [&](std::uint32_t v) { return e.path() == published_path(v); });
    if (name.starts_with("published-v") && !kept) {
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
