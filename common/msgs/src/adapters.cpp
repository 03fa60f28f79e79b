#include "spikeservo/msgs/adapters.hpp"

namespace spikeservo::msgs {

namespace wire = spikeservo::msg;

namespace {
wire::Vector3 vec(const Eigen::Vector3d& v) {
  wire::Vector3 m;
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
  return m;
}
Eigen::Vector3d vec(const wire::Vector3& m) { return {m.x(), m.y(), m.z()}; }

wire::Quaternion quat(const Eigen::Quaterniond& q) {
  wire::Quaternion m;
  m.w(q.w());
  m.x(q.x());
  m.y(q.y());
  m.z(q.z());
  return m;
}
Eigen::Quaterniond quat(const wire::Quaternion& m) { return {m.w(), m.x(), m.y(), m.z()}; }

std::optional<EpisodeEvent> event_from_wire(std::uint8_t v) {
  if (v == wire::EpisodeStatus_Constants::EVENT_STARTED) return EpisodeEvent::Started;
  if (v == wire::EpisodeStatus_Constants::EVENT_FINISHED) return EpisodeEvent::Finished;
  return std::nullopt;
}
std::optional<EpisodeOutcome> outcome_from_wire(std::uint8_t v) {
  if (v > static_cast<std::uint8_t>(EpisodeOutcome::SourceLost)) return std::nullopt;
  return static_cast<EpisodeOutcome>(v);
}
}  // namespace

// The domain enum's values are the wire constants; these asserts keep the two in step.
static_assert(static_cast<std::uint8_t>(CommandSource::None) == wire::Command_Constants::SOURCE_NONE);
static_assert(static_cast<std::uint8_t>(CommandSource::Expert) == wire::Command_Constants::SOURCE_EXPERT);
static_assert(static_cast<std::uint8_t>(CommandSource::Snn) == wire::Command_Constants::SOURCE_SNN);
static_assert(static_cast<std::uint8_t>(CommandSource::External) == wire::Command_Constants::SOURCE_EXTERNAL);
static_assert(static_cast<std::uint8_t>(EpisodeOutcome::Completed) == wire::EpisodeStatus_Constants::OUTCOME_COMPLETED);
static_assert(static_cast<std::uint8_t>(EpisodeOutcome::Crashed) == wire::EpisodeStatus_Constants::OUTCOME_CRASHED);
static_assert(static_cast<std::uint8_t>(EpisodeOutcome::OutOfBounds) ==
              wire::EpisodeStatus_Constants::OUTCOME_OUT_OF_BOUNDS);
static_assert(static_cast<std::uint8_t>(EpisodeOutcome::Aborted) == wire::EpisodeStatus_Constants::OUTCOME_ABORTED);
static_assert(static_cast<std::uint8_t>(EpisodeOutcome::Rejected) == wire::EpisodeStatus_Constants::OUTCOME_REJECTED);
static_assert(static_cast<std::uint8_t>(EpisodeOutcome::SourceLost) ==
              wire::EpisodeStatus_Constants::OUTCOME_SOURCE_LOST);
static_assert(static_cast<std::uint8_t>(EpisodeEvent::Started) == wire::EpisodeStatus_Constants::EVENT_STARTED);
static_assert(static_cast<std::uint8_t>(EpisodeEvent::Finished) == wire::EpisodeStatus_Constants::EVENT_FINISHED);

std::optional<CommandSource> source_from_wire(std::uint8_t value) {
  if (value > wire::Command_Constants::SOURCE_EXTERNAL) return std::nullopt;
  return static_cast<CommandSource>(value);
}

std::uint8_t source_to_wire(CommandSource source) { return static_cast<std::uint8_t>(source); }

void to_msg(const VelocityCommand& c, wire::Command& m) {
  m.episode_id(c.episode_id);
  m.step(c.step);
  m.source(source_to_wire(c.source));
  m.v_w().x(c.v_W.x());
  m.v_w().y(c.v_W.y());
  m.v_w().z(c.v_W.z());
  m.yaw_rate_radps(c.yaw_rate_radps);
}

wire::Command to_msg(const VelocityCommand& c) {
  wire::Command m;
  to_msg(c, m);
  return m;
}

std::optional<VelocityCommand> from_msg(const wire::Command& m) {
  const auto source = source_from_wire(m.source());
  if (!source) return std::nullopt;
  VelocityCommand c;
  c.episode_id = m.episode_id();
  c.step = m.step();
  c.source = *source;
  c.v_W = vec(m.v_w());
  c.yaw_rate_radps = m.yaw_rate_radps();
  return c;
}

void to_msg(const VehicleState& s, wire::State& m) {
  m.episode_id(s.episode_id);
  m.step(s.step);
  m.episode_seed(s.episode.seed);
  m.episode_steps(s.episode.num_steps);
  m.snn_weights_version(s.episode.snn_weights_version);
  m.sim_time_s(s.sim_time_s);
  m.p_w(vec(s.body.p_W));
  m.v_w(vec(s.body.v_W));
  m.q_wb(quat(s.body.q_WB));
  m.omega_b(vec(s.body.omega_B));
  m.active_source(source_to_wire(s.active_source));
  m.applied_source(source_to_wire(s.applied_source));
  m.applied_v_w(vec(s.applied_v_W));
  m.applied_yaw_rate_radps(s.applied_yaw_rate_radps);
  m.motor_pwm(s.motor_pwm);
  m.rotor_speed_radps(s.rotor_speed_radps);
  m.terminal(s.terminal);
  m.crashed(s.crashed);
  m.out_of_bounds(s.out_of_bounds);
  m.watchdog_active(s.watchdog_active);
  m.missed_deadlines(s.missed_deadlines);
  m.rejected_commands(s.rejected_commands);
}

wire::State to_msg(const VehicleState& s) {
  wire::State m;
  to_msg(s, m);
  return m;
}

std::optional<VehicleState> from_msg(const wire::State& m) {
  const auto active = source_from_wire(m.active_source());
  const auto applied = source_from_wire(m.applied_source());
  if (!active || !applied) return std::nullopt;
  VehicleState s;
  s.episode_id = m.episode_id();
  s.step = m.step();
  s.episode = {m.episode_seed(), m.episode_steps(), m.snn_weights_version()};
  s.sim_time_s = m.sim_time_s();
  s.body.p_W = vec(m.p_w());
  s.body.v_W = vec(m.v_w());
  s.body.q_WB = quat(m.q_wb());
  s.body.omega_B = vec(m.omega_b());
  s.active_source = *active;
  s.applied_source = *applied;
  s.applied_v_W = vec(m.applied_v_w());
  s.applied_yaw_rate_radps = m.applied_yaw_rate_radps();
  s.motor_pwm = m.motor_pwm();
  s.rotor_speed_radps = m.rotor_speed_radps();
  s.terminal = m.terminal();
  s.crashed = m.crashed();
  s.out_of_bounds = m.out_of_bounds();
  s.watchdog_active = m.watchdog_active();
  s.missed_deadlines = m.missed_deadlines();
  s.rejected_commands = m.rejected_commands();
  return s;
}

wire::EpisodeRequest to_msg(const EpisodeRequest& r) {
  wire::EpisodeRequest m;
  m.episode_id(r.episode_id);
  m.seed(r.seed);
  m.p0_w(vec(r.pose.p_W));
  m.yaw0_rad(r.pose.yaw_rad);
  m.num_steps(r.num_steps);
  m.source(source_to_wire(r.source));
  auto& schedule = m.source_schedule();
  schedule.resize(r.source_schedule.size());
  for (std::size_t k = 0; k < schedule.size(); ++k) schedule[k] = source_to_wire(r.source_schedule[k]);
  m.snn_weights_version(r.snn_weights_version);
  return m;
}

std::optional<EpisodeRequest> from_msg(const wire::EpisodeRequest& m) {
  const auto source = source_from_wire(m.source());
  if (!source) return std::nullopt;
  EpisodeRequest r;
  r.episode_id = m.episode_id();
  r.seed = m.seed();
  r.pose.p_W = vec(m.p0_w());
  r.pose.yaw_rad = m.yaw0_rad();
  r.num_steps = m.num_steps();
  r.source = *source;
  r.source_schedule.reserve(m.source_schedule().size());
  for (const std::uint8_t v : m.source_schedule()) {
    const auto s = source_from_wire(v);
    if (!s) return std::nullopt;
    r.source_schedule.push_back(*s);
  }
  r.snn_weights_version = m.snn_weights_version();
  return r;
}

wire::EpisodeStatus to_msg(const EpisodeStatus& s) {
  wire::EpisodeStatus m;
  m.episode_id(s.episode_id);
  m.seed(s.seed);
  m.event(static_cast<std::uint8_t>(s.event));
  m.outcome(static_cast<std::uint8_t>(s.outcome));
  m.reason(s.reason.size() > 255 ? s.reason.substr(0, 255) : s.reason);
  m.steps_completed(s.steps_completed);
  m.missed_deadlines(s.missed_deadlines);
  m.rejected_commands(s.rejected_commands);
  m.sim_time_s(s.sim_time_s);
  m.wall_time_s(s.wall_time_s);
  m.physics_time_s(s.physics_time_s);
  m.final_p_w(vec(s.final_p_W));
  m.final_v_w(vec(s.final_v_W));
  return m;
}

std::optional<EpisodeStatus> from_msg(const wire::EpisodeStatus& m) {
  const auto event = event_from_wire(m.event());
  const auto outcome = outcome_from_wire(m.outcome());
  if (!event || !outcome) return std::nullopt;
  EpisodeStatus s;
  s.episode_id = m.episode_id();
  s.seed = m.seed();
  s.event = *event;
  s.outcome = *outcome;
  s.reason = m.reason();
  s.steps_completed = m.steps_completed();
  s.missed_deadlines = m.missed_deadlines();
  s.rejected_commands = m.rejected_commands();
  s.sim_time_s = m.sim_time_s();
  s.wall_time_s = m.wall_time_s();
  s.physics_time_s = m.physics_time_s();
  s.final_p_W = vec(m.final_p_w());
  s.final_v_W = vec(m.final_v_w());
  return s;
}

wire::SourceSelect to_msg(const SourceSelect& s) {
  wire::SourceSelect m;
  m.source(source_to_wire(s.source));
  m.episode_id(s.episode_id);
  m.effective_step(s.effective_step);
  m.requested_by(s.requested_by.size() > 63 ? s.requested_by.substr(0, 63) : s.requested_by);
  return m;
}

std::optional<SourceSelect> from_msg(const wire::SourceSelect& m) {
  const auto source = source_from_wire(m.source());
  if (!source || *source == CommandSource::None) return std::nullopt;
  if (m.effective_step() < SourceSelect::kNextStep) return std::nullopt;
  SourceSelect s;
  s.source = *source;
  s.episode_id = m.episode_id();
  s.effective_step = m.effective_step();
  s.requested_by = m.requested_by();
  return s;
}

static_assert(EndpointReport::kMaxListedParticipants == wire::NodeStatus_Constants::MAX_MATCHED_PARTICIPANTS,
              "the domain's bound is the IDL's");

NodeReport from_msg(const wire::NodeStatus& m) {
  NodeReport n{m.node().to_string(), m.pid(),  m.host().to_string(),   m.state(), m.episode_id(),
               m.step(),             m.uptime_s(), m.detail().to_string(), {},        m.participant().to_string()};
  n.endpoints.reserve(m.endpoints().size());
  for (const auto& e : m.endpoints()) {
    EndpointReport r{e.topic().to_string(), e.is_writer(), e.matched(), {}};
    r.matched_participants.reserve(e.matched_participants().size());
    for (const auto& id : e.matched_participants()) r.matched_participants.push_back(id.to_string());
    n.endpoints.push_back(std::move(r));
  }
  return n;
}

wire::SourceSwitch to_msg(const SourceSwitch& s) {
  wire::SourceSwitch m;
  m.source(source_to_wire(s.source));
  m.previous_source(source_to_wire(s.previous_source));
  m.episode_id(s.episode_id);
  m.effective_step(s.effective_step);
  m.requested_step(s.requested_step);
  m.late(s.late);
  m.requested_by(s.requested_by.size() > 63 ? s.requested_by.substr(0, 63) : s.requested_by);
  return m;
}

std::optional<SourceSwitch> from_msg(const wire::SourceSwitch& m) {
  const auto source = source_from_wire(m.source());
  const auto previous = source_from_wire(m.previous_source());
  if (!source || !previous || m.effective_step() < SourceSwitch::kBetweenEpisodes ||
      m.requested_step() < SourceSelect::kNextStep) {
    return std::nullopt;
  }
  SourceSwitch s;
  s.source = *source;
  s.previous_source = *previous;
  s.episode_id = m.episode_id();
  s.effective_step = m.effective_step();
  s.requested_step = m.requested_step();
  s.late = m.late();
  s.requested_by = m.requested_by();
  return s;
}

wire::Features to_msg(const FeatureVector& f) {
  wire::Features m;
  m.episode_id(f.episode_id);
  m.step(f.step);
  m.episode_seed(f.episode.seed);
  m.episode_steps(f.episode.num_steps);
  m.snn_weights_version(f.episode.snn_weights_version);
  m.q(f.o[0]);
  m.dx(f.o[1]);
  m.dy(f.o[2]);
  m.s(f.o[3]);
  m.gx(f.o[4]);
  m.gy(f.o[5]);
  m.valid(f.valid);
  m.visible(f.visible);
  m.frames_since_seen(f.frames_since_seen);
  m.corners_px(f.corners_px);
  m.compute_time_s(f.compute_time_s);
  return m;
}

FeatureVector from_msg(const wire::Features& m) {
  FeatureVector f;
  f.episode_id = m.episode_id();
  f.step = m.step();
  f.episode = {m.episode_seed(), m.episode_steps(), m.snn_weights_version()};
  f.o = {m.q(), m.dx(), m.dy(), m.s(), m.gx(), m.gy()};
  f.valid = m.valid();
  f.visible = m.visible();
  f.frames_since_seen = m.frames_since_seen();
  f.corners_px = m.corners_px();
  f.compute_time_s = m.compute_time_s();
  return f;
}

wire::SnnTelemetry to_msg(const SnnTelemetrySample& t) {
  wire::SnnTelemetry m;
  m.episode_id(t.episode_id);
  m.step(t.step);
  m.mean_rate(t.mean_rate);
  m.spike_count(t.spike_count);
  m.weights_version(t.weights_version);
  m.v_cmd(t.v_cmd);
  m.compute_time_s(t.compute_time_s);
  return m;
}

SnnTelemetrySample from_msg(const wire::SnnTelemetry& m) {
  SnnTelemetrySample t;
  t.episode_id = m.episode_id();
  t.step = m.step();
  t.mean_rate = m.mean_rate();
  t.spike_count = m.spike_count();
  t.weights_version = m.weights_version();
  t.v_cmd = m.v_cmd();
  t.compute_time_s = m.compute_time_s();
  return t;
}

static_assert(SnnWeightsUpdate::kFormatSafetensors == wire::SnnWeights_Constants::FORMAT_SAFETENSORS);

wire::SnnWeights to_msg(const SnnWeightsUpdate& w) {
  wire::SnnWeights m;
  m.version(w.version);
  m.format(w.format);
  m.crc32(w.crc32);
  m.episodes_trained(w.episodes_trained);
  // The IDL bounds the note to 256 characters; a longer one is cut rather than refused.
  m.note(w.note.substr(0, 255));
  m.blob(w.blob);
  return m;
}

SnnWeightsUpdate from_msg(const wire::SnnWeights& m) {
  SnnWeightsUpdate w;
  w.version = m.version();
  w.format = m.format();
  w.crc32 = m.crc32();
  w.episodes_trained = m.episodes_trained();
  w.note = m.note().to_string();
  w.blob = m.blob();
  return w;
}

}  // namespace spikeservo::msgs
