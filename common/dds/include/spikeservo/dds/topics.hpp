#pragma once
// The topic contract in one typed table: each topic's name, type, scope (per worker or global),
// the QoS role of its writers, the QoS roles its readers may use, and which identities may
// publish it under the secure profile. Every node, the CLI and the tests create their endpoints
// from this table (dds::Writer / dds::Reader take a Topic), and `spikeservo topics` prints it for
// tools (deploy/security/make-certs.sh builds its grants from it).
//
// Names follow ROS 2's conventions so ROS 2 tools can see them (types use fastddsgen -typeros2):
// the DDS topic of `spikeservo/state` is rt/spikeservo/state, and in the namespace w1 (a worker,
// docs/architecture.md) rt/w1/spikeservo/state. Global topics never take a namespace.
// The roles are profiles "<role>_writer" / "<role>_reader" in deploy/dds/spikeservo_profiles.xml.

#include "spikeservo/common/worker_namespace.hpp"

#include <spikeservo/msg/CameraImagePubSubTypes.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <spikeservo/msg/SnnTelemetryPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/SourceSwitchPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace spikeservo::dds {

namespace qos {
// Per-step lockstep data (state, command, features, telemetry): reliable, deep history; the
// writers keep it for late-matching recorders (transient-local). Loss is repaired on the periodic
// heartbeat only: a heartbeat with every sample cost every matched reader, a viewer's too,
// messages and wake-ups each step (docs/architecture.md).
inline constexpr std::string_view kStream = "stream";
// The readers a lockstep step waits on (physics: Command, Features; expert and camera: State;
// snn_inference: Features): reliable, volatile, and an unread sample is never evicted by later
// ones (a flood on the topic once evicted the active source's Command); a full reader makes
// reliable writers resend after their next heartbeat instead. Its owner must drain it, also
// while idle. A reader profile; it matches the stream writers.
inline constexpr std::string_view kLockstep = "lockstep";
// Readers that record whole episodes of the stream topics (the learner, the evaluator):
// transient-local, so what a writer wrote before it matched the recorder still arrives.
inline constexpr std::string_view kRecorder = "recorder";
// One-shot requests (episode_request): reliable, volatile, never replayed to a restarted node.
inline constexpr std::string_view kRequest = "request";
// Episode lifecycle (episode_status): reliable, transient-local, a few recent events.
inline constexpr std::string_view kEvents = "events";
// Current values (source_select, node_status, camera_image): reliable, transient-local, depth 1
// per key.
inline constexpr std::string_view kLatched = "latched";
// Physics's SourceSelect reader: like latched, but the newest 16 selections, so that two
// requesters within one step (the CLI and a viewer, two clicks) do not overwrite each other's
// before physics reads them between steps. A reader profile; it matches the latched writers.
inline constexpr std::string_view kSelections = "selections";
// SnnWeights: like latched, but the newest 9 versions: with N <= 8 workers a plan flies a version
// up to N old, and an snn_inference that joins late must still get every version a plan can
// name (docs/training.md, "Several workers").
inline constexpr std::string_view kWeights = "weights";
// Live viewers that only want the newest sample: best effort, depth 1 (a reader profile; it
// matches the latched and stream writers).
inline constexpr std::string_view kViewer = "viewer";
}  // namespace qos

enum class Scope : std::uint8_t {
  Worker,  // one per vehicle simulation: takes the worker's namespace
  Global,  // one for the whole domain (weights, node status): never namespaced
};

// One row of the table, untyped (for listing).
struct TopicSpec {
  std::string_view name;         // without the rt/ prefix and namespace, e.g. "spikeservo/state"
  std::string_view type;         // IDL type, e.g. "spikeservo::msg::State"
  Scope scope;
  std::string_view writer_role;
  std::array<std::string_view, 4> reader_roles;  // the first is the usual one; empty = unused
  std::array<std::string_view, 6> publishers;    // identities granted to publish (secure profile)

  [[nodiscard]] bool allows_reader_role(std::string_view role) const;
};

// A row with its generated type: what dds::Writer and dds::Reader are made from.
template <class PubSubType>
struct Topic {
  using Type = PubSubType;
  TopicSpec spec;
};

namespace topics {
using namespace ::spikeservo::msg;
inline constexpr Topic<StatePubSubType> kState{
    {"spikeservo/state", "spikeservo::msg::State", Scope::Worker, qos::kStream,
     {qos::kLockstep, qos::kRecorder, qos::kStream, qos::kViewer}, {"physics"}}};
inline constexpr Topic<CommandPubSubType> kCommand{
    {"spikeservo/command", "spikeservo::msg::Command", Scope::Worker, qos::kStream,
     {qos::kLockstep, qos::kRecorder, qos::kStream, qos::kViewer}, {"expert", "snn_inference"}}};
inline constexpr Topic<FeaturesPubSubType> kFeatures{
    {"spikeservo/features", "spikeservo::msg::Features", Scope::Worker, qos::kStream,
     {qos::kLockstep, qos::kRecorder, qos::kStream, qos::kViewer}, {"camera"}}};
inline constexpr Topic<SnnTelemetryPubSubType> kSnnTelemetry{
    {"spikeservo/snn_telemetry", "spikeservo::msg::SnnTelemetry", Scope::Worker, qos::kStream,
     {qos::kRecorder, qos::kStream, qos::kViewer}, {"snn_inference"}}};
// Physics is its only reader; a requester knows physics has a request when physics's
// EpisodeStatus(STARTED) for its id arrives (the episode client).
inline constexpr Topic<EpisodeRequestPubSubType> kEpisodeRequest{
    {"spikeservo/episode_request", "spikeservo::msg::EpisodeRequest", Scope::Worker, qos::kRequest,
     {qos::kRequest}, {"cli"}}};
inline constexpr Topic<EpisodeStatusPubSubType> kEpisodeStatus{
    {"spikeservo/episode_status", "spikeservo::msg::EpisodeStatus", Scope::Worker, qos::kEvents,
     {qos::kEvents}, {"physics"}}};
inline constexpr Topic<SourceSelectPubSubType> kSourceSelect{
    {"spikeservo/source_select", "spikeservo::msg::SourceSelect", Scope::Worker, qos::kLatched,
     {qos::kLatched, qos::kSelections}, {"cli", "viewer"}}};
// Physics's answer to each SourceSelect it applied: the episode and step it took effect at.
inline constexpr Topic<SourceSwitchPubSubType> kSourceSwitch{
    {"spikeservo/source_switch", "spikeservo::msg::SourceSwitch", Scope::Worker, qos::kEvents,
     {qos::kEvents}, {"physics"}}};
inline constexpr Topic<CameraImagePubSubType> kCameraImage{
    {"spikeservo/camera_image", "spikeservo::msg::CameraImage", Scope::Worker, qos::kLatched,
     {qos::kLatched, qos::kViewer}, {"camera"}}};
inline constexpr Topic<SnnWeightsPubSubType> kSnnWeights{
    {"spikeservo/snn_weights", "spikeservo::msg::SnnWeights", Scope::Global, qos::kWeights,
     {qos::kWeights}, {"snn_learner"}}};
inline constexpr Topic<NodeStatusPubSubType> kNodeStatus{
    {"spikeservo/node_status", "spikeservo::msg::NodeStatus", Scope::Global, qos::kLatched,
     {qos::kLatched}, {"physics", "camera", "expert", "snn_inference", "snn_learner", "viewer"}}};
}  // namespace topics

// Every row, in a fixed order.
std::span<const TopicSpec> all_topics();

// The DDS topic name: rt/[<namespace>/]<name>; a global topic ignores the namespace.
std::string topic_name(const TopicSpec& topic, std::string_view ns = {});


}  // namespace spikeservo::dds
