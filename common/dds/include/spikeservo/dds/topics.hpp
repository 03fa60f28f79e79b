#pragma once
// Topic names and QoS roles: the one place that says which topic uses which profile.
// Names follow ROS 2's "rt/" convention so ROS 2 tools can see them (types use -typeros2).
// The roles are profiles in deploy/dds/spikeservo_profiles.xml; docs/architecture.md explains each.

#include <string_view>

namespace spikeservo::dds {

namespace topics {
inline constexpr std::string_view kState = "rt/spikeservo/state";
inline constexpr std::string_view kCommand = "rt/spikeservo/command";
inline constexpr std::string_view kFeatures = "rt/spikeservo/features";
// Physics is its only reader: the CLI and the learner take "my request writer matched a reader
// and every reader acknowledged" to mean physics has the request.
inline constexpr std::string_view kEpisodeRequest = "rt/spikeservo/episode_request";
inline constexpr std::string_view kEpisodeStatus = "rt/spikeservo/episode_status";
inline constexpr std::string_view kSourceSelect = "rt/spikeservo/source_select";
inline constexpr std::string_view kSnnTelemetry = "rt/spikeservo/snn_telemetry";
inline constexpr std::string_view kSnnWeights = "rt/spikeservo/snn_weights";
inline constexpr std::string_view kCameraImage = "rt/spikeservo/camera_image";
inline constexpr std::string_view kNodeStatus = "rt/spikeservo/node_status";
}  // namespace topics

namespace qos {
// Per-step lockstep data (state, command, features, telemetry): reliable, deep history; the
// writers keep it for late-matching recorders (transient-local), the lockstep readers never get
// replays (volatile).
inline constexpr std::string_view kStream = "stream";
// Readers that record whole episodes of the stream topics (the learner, the evaluator): as
// `stream`, but transient-local, so what a writer wrote before it matched the recorder still
// arrives (a reader profile; it matches the stream writers).
inline constexpr std::string_view kRecorder = "recorder";
// The readers a lockstep step waits on (physics: Command, Features; expert and camera: State;
// snn_inference: Features): as `stream`, but an unread sample is never evicted by later ones (a
// flood on the topic once evicted the active source's Command); a full reader makes reliable
// writers resend after their next heartbeat instead (a reader profile; it matches the stream
// writers). Its owner must drain it, also while idle.
inline constexpr std::string_view kLockstep = "lockstep";
// One-shot requests (episode_request): reliable, volatile, never replayed to a restarted node.
inline constexpr std::string_view kRequest = "request";
// Episode lifecycle (episode_status): reliable, transient-local, a few recent events.
inline constexpr std::string_view kEvents = "events";
// Current values (source_select, snn_weights, node_status, camera_image): reliable,
// transient-local, depth 1.
inline constexpr std::string_view kLatched = "latched";
// Live viewers of camera_image that only want the newest frame: best effort, depth 1 (a reader
// profile; it matches the latched writer).
inline constexpr std::string_view kViewer = "viewer";
}  // namespace qos

}  // namespace spikeservo::dds
