#pragma once
// The viewer's DDS-free core: turns the domain samples of each worker namespace into the
// channels a Foxglove client sees, and bounds what it sends. One channel per topic and namespace
// (JSON, with a JSON Schema): State, Command, Features, SnnTelemetry, EpisodeStatus, SourceSwitch,
// NodeStatus (global), the camera as foxglove.CompressedImage, and the 3-D scene as
// foxglove.SceneUpdate (vehicle, board, marker, p*, the path flown) and foxglove.FrameTransform.
//
// Rates: per-step topics are sent at most stream_rate_hz per channel, the scene scene_rate_hz,
// images image_rate_hz (wall clock, the caller's `now_ns`); a State of step 0 or a terminal one,
// and every lifecycle message, always go out when they reach the hub. Nothing is encoded for a
// channel nobody subscribed to.

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/viewer/foxglove_server.hpp"
#include "spikeservo/viewer/viewer_config.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace spikeservo::viewer {

// The topics' names without namespace (dds::topics' table), given by the node so that this
// library needs no DDS.
struct ViewerTopicNames {
  std::string state, command, features, snn_telemetry, episode_status, source_switch, camera_image, node_status,
      source_select;
};

// "/<name>" or "/<ns>/<name>": the DDS topic name without its rt/ prefix, as ROS 2 tools show it.
std::string channel_topic(std::string_view ns, std::string_view name);

// A JSON Schema (draft 2020-12) describing `example`'s fields and their JSON types.
nlohmann::ordered_json json_schema_of(const nlohmann::ordered_json& example, std::string_view title);

// The per-step inputs of a namespace. The node reads one from DDS only while a client watches a
// channel made from it: an unwatched viewer costs the lockstep nothing.
enum class Feed : std::uint8_t { State, Command, Features, Telemetry, Image };

class ViewerHub {
 public:
  ViewerHub(const ViewerConfig& config, const WorldConfig& world, ViewerTopicNames names, MessageSink& sink);

  // Advertises the namespace's channels; true when it is new.
  bool add_namespace(const std::string& ns);
  [[nodiscard]] bool has_namespace(const std::string& ns) const { return spaces_.count(ns) != 0; }

  void on_state(const std::string& ns, const VehicleState& s, std::uint64_t now_ns);
  void on_command(const std::string& ns, const VelocityCommand& c, std::uint64_t now_ns);
  void on_features(const std::string& ns, const FeatureVector& f, std::uint64_t now_ns);
  void on_telemetry(const std::string& ns, const SnnTelemetrySample& t, std::uint64_t now_ns);
  void on_episode_status(const std::string& ns, const EpisodeStatus& s, std::uint64_t now_ns);
  void on_source_switch(const std::string& ns, const SourceSwitch& s, std::uint64_t now_ns);
  void on_node_status(const NodeReport& n, std::uint64_t now_ns);
  // Whether a client is subscribed to a channel `feed` makes (State: the state, scene or transform).
  [[nodiscard]] bool watched(const std::string& ns, Feed feed) const;
  // Whether a camera frame would be sent now: the caller encodes only then.
  [[nodiscard]] bool image_due(const std::string& ns, std::uint64_t now_ns) const;
  void on_camera_jpeg(const std::string& ns, std::span<const std::uint8_t> jpeg, std::uint64_t now_ns);

  // The path kept for the scene (tests).
  [[nodiscard]] const std::vector<Eigen::Vector3d>& trajectory(const std::string& ns) const;

 private:
  struct Channels {
    ChannelId state = 0, command = 0, features = 0, telemetry = 0, episode_status = 0, source_switch = 0, image = 0,
              scene = 0, transform = 0;
  };
  struct Space {
    Channels ch;
    std::map<std::uint64_t, std::uint64_t> last_sent_ns;  // by rate_key
    std::uint32_t episode_id = 0;
    std::vector<Eigen::Vector3d> path;
    std::optional<VehicleState> last_state;
  };

  // What one rate limit applies to: a channel, or one source on it.
  static std::uint64_t rate_key(ChannelId ch, std::uint8_t sub = 0) { return (std::uint64_t{ch} << 8U) | sub; }
  bool due(Space& sp, std::uint64_t key, std::uint64_t period_ns, std::uint64_t now_ns, bool force);
  void send(ChannelId ch, std::uint64_t now_ns, const nlohmann::ordered_json& payload);
  void extend_path(Space& sp, const VehicleState& s);
  void send_scene(const std::string& ns, Space& sp, std::uint64_t now_ns);
  ChannelId channel(std::string_view ns, std::string_view name, std::string_view schema_name,
                    const nlohmann::ordered_json& example);

  ViewerConfig config_;
  WorldConfig world_;
  ViewerTopicNames names_;
  MessageSink& sink_;
  ChannelId node_status_ = 0;
  std::map<std::string, Space> spaces_;
  std::uint64_t stream_period_ns_;
  std::uint64_t scene_period_ns_;
  std::uint64_t image_period_ns_;
};

// A SourceSelect a client published (JSON): {"source": "expert" | "snn" | "external" or the IDL
// number, "effective_step": -1 (default) or k >= 0, "episode_id": 0 (default)}. The error says
// what is wrong; requested_by is left for the caller.
std::variant<SourceSelect, std::string> parse_source_select(std::string_view json_text);

}  // namespace spikeservo::viewer
