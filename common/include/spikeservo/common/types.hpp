#pragma once
// Domain types shared by the service cores. They mirror the IDL messages but are plain C++ with
// Eigen members; cores never see generated DDS types (conversion: spikeservo/msgs/adapters.hpp).

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace spikeservo {

enum class CommandSource : std::uint8_t { None = 0, Expert = 1, Snn = 2, External = 3 };

std::string_view to_string(CommandSource source);
// Accepts "none", "expert", "snn", "external" (case-sensitive, as typed on the command line).
std::optional<CommandSource> parse_command_source(std::string_view text);

struct VelocityCommand {
  std::uint32_t episode_id = 0;
  std::uint32_t step = 0;
  CommandSource source = CommandSource::None;
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // [m/s], world frame
  double yaw_rate_radps = 0.0;                    // about +z_W, counter-clockwise positive
};

// What a consumer of per-step samples needs to start an episode, carried in every State and
// Features sample (from the EpisodeRequest): no other topic, no waiting.
struct EpisodeContext {
  std::uint64_t seed = 0;                  // the request's seed (the camera's noise stream)
  std::uint32_t num_steps = 0;             // control steps requested
  std::uint32_t snn_weights_version = 0;   // SnnWeights version the SNN flies; 0 = its newest
};

// Rigid-body truth of the vehicle.
struct BodyState {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();      // centre of mass in W [m]
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();      // [m/s], expressed in W
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d omega_B = Eigen::Vector3d::Zero();  // [rad/s], expressed in B
};

// Everything State(k) carries; see idl/spikeservo/msg/State.idl for field semantics.
struct VehicleState {
  std::uint32_t episode_id = 0;
  std::uint32_t step = 0;
  EpisodeContext episode;
  double sim_time_s = 0.0;
  BodyState body;
  CommandSource active_source = CommandSource::None;
  CommandSource applied_source = CommandSource::None;
  Eigen::Vector3d applied_v_W = Eigen::Vector3d::Zero();
  double applied_yaw_rate_radps = 0.0;
  std::array<double, 4> motor_pwm{};
  std::array<double, 4> rotor_speed_radps{};
  bool terminal = false;
  bool crashed = false;
  bool out_of_bounds = false;
  bool watchdog_active = false;
  std::uint32_t missed_deadlines = 0;
  std::uint32_t rejected_commands = 0;
};

struct InitialPose {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // [m]
  double yaw_rad = 0.0;                           // about +z_W; the vehicle starts level and at rest
};

struct EpisodeRequest {
  std::uint32_t episode_id = 0;
  std::uint64_t seed = 0;
  InitialPose pose;
  std::uint32_t num_steps = 0;
  CommandSource source = CommandSource::Expert;  // None = keep the latched selection
  // Per-step driver (entry k answers State(k)); empty = `source` throughout, else num_steps
  // entries. A source selection taking effect during the episode overrides it from then on.
  std::vector<CommandSource> source_schedule;
  std::uint32_t snn_weights_version = 0;  // 0 = whichever version snn_inference has newest
};

enum class EpisodeEvent : std::uint8_t { Started = 1, Finished = 2 };
enum class EpisodeOutcome : std::uint8_t {
  None = 0, Completed = 1, Crashed = 2, OutOfBounds = 3, Aborted = 4, Rejected = 5, SourceLost = 6
};
std::string_view to_string(EpisodeOutcome outcome);

struct EpisodeStatus {
  std::uint32_t episode_id = 0;
  std::uint64_t seed = 0;
  EpisodeEvent event = EpisodeEvent::Started;
  EpisodeOutcome outcome = EpisodeOutcome::None;
  std::string reason;
  std::uint32_t steps_completed = 0;
  std::uint32_t missed_deadlines = 0;
  std::uint32_t rejected_commands = 0;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  double physics_time_s = 0.0;  // wall time spent integrating, without the waits
  Eigen::Vector3d final_p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d final_v_W = Eigen::Vector3d::Zero();
};

struct SourceSelect {
  static constexpr std::int64_t kNextStep = -1;
  CommandSource source = CommandSource::Expert;
  std::uint32_t episode_id = 0;           // with a scheduled step: 0 = whichever episode is running
  std::int64_t effective_step = kNextStep;
  std::string requested_by;
};

// A NodeStatus sample (idl/spikeservo/msg/NodeStatus.idl): what `spikeservo status` and the viewer show.
struct EndpointReport {
  // The most participants a NodeStatus lists per endpoint (the IDL's
  // NodeStatus_Constants::MAX_MATCHED_PARTICIPANTS; the adapters check they agree). A full list
  // may have left one out.
  static constexpr std::size_t kMaxListedParticipants = 16;
  std::string topic;
  bool is_writer = false;
  std::uint32_t matched = 0;                       // remote endpoints, of any participant
  std::vector<std::string> matched_participants;   // their participants' ids (NodeReport::participant)
};

struct NodeReport {
  std::string node;
  std::uint32_t pid = 0;
  std::string host;
  std::uint8_t state = 0;  // NodeStatus_Constants::STATE_*
  std::uint32_t episode_id = 0;
  std::uint32_t step = 0;
  double uptime_s = 0.0;
  std::string detail;
  std::vector<EndpointReport> endpoints;
  std::string participant;  // its DDS participant's GUID prefix, 24 hex digits
};

// "starting", "idle", "running", "stopping", or "?" for an unknown NodeStatus state.
std::string_view node_state_name(std::uint8_t state);

// Where physics applied a SourceSelect (docs/architecture.md, "Switching the source at run time").
struct SourceSwitch {
  static constexpr std::int64_t kBetweenEpisodes = -1;
  CommandSource source = CommandSource::Expert;           // active from effective_step on
  CommandSource previous_source = CommandSource::Expert;  // active before it
  std::uint32_t episode_id = 0;                // 0: between episodes
  std::int64_t effective_step = kBetweenEpisodes;  // State(k) is the first with `source` active
  std::int64_t requested_step = SourceSelect::kNextStep;
  bool late = false;                           // scheduled for an earlier step than it could be applied at
  std::string requested_by;
};

// The camera's 6-D observation o = [q, dx, dy, s, gx, gy] plus detection details (docs/features.md).
struct FeatureVector {
  std::uint32_t episode_id = 0;
  std::uint32_t step = 0;
  EpisodeContext episode;  // copied from the State it was rendered from
  std::array<float, 6> o{};  // q, dx, dy, s, gx, gy
  bool valid = true;
  bool visible = false;
  std::uint32_t frames_since_seen = 0;
  std::array<float, 8> corners_px{};
  double compute_time_s = 0.0;
};

// The range the camera clamps each observation component to (services/camera/src/
// feature_extractor.cpp, docs/features.md): q and s in [0, 1], dx, dy, gx and gy in [-1, 1].
inline constexpr std::array<float, 6> kObservationLo{0.0F, -1.0F, -1.0F, 0.0F, -1.0F, -1.0F};
inline constexpr std::array<float, 6> kObservationHi{1.0F, 1.0F, 1.0F, 1.0F, 1.0F, 1.0F};
// Whether every component is finite and inside that range.
[[nodiscard]] bool observation_in_range(const std::array<float, 6>& o);
// The camera's rule for any other producer: a non-finite component becomes 0, the rest are
// clamped to the range. Returns whether anything changed.
bool clamp_observation(std::array<float, 6>& o);

struct SnnTelemetrySample {
  std::uint32_t episode_id = 0;
  std::uint32_t step = 0;
  float mean_rate = 0.0F;
  std::uint32_t spike_count = 0;
  std::uint32_t weights_version = 0;
  std::array<float, 3> v_cmd{};
  double compute_time_s = 0.0;
};

// A published set of policy weights (idl/spikeservo/msg/SnnWeights.idl). The blob is opaque here;
// snn_core encodes, checks (format, CRC-32) and decodes it.
struct SnnWeightsUpdate {
  static constexpr std::uint8_t kFormatSafetensors = 1;
  std::uint32_t version = 0;  // > 0, increasing per publisher
  std::uint8_t format = kFormatSafetensors;
  std::uint32_t crc32 = 0;    // zlib CRC-32 of blob
  std::uint32_t episodes_trained = 0;
  std::string note;
  std::vector<std::uint8_t> blob;
};

}  // namespace spikeservo
