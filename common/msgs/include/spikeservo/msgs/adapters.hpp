#pragma once
// to_msg / from_msg: the only code that knows both the domain types and the generated IDL types.
// from_msg returns std::nullopt for a message whose enumerated fields hold unknown values; range
// and finiteness checks belong to the consumer, which knows its limits.

#include "spikeservo/common/types.hpp"

#include <spikeservo/msg/Command.h>
#include <spikeservo/msg/EpisodeRequest.h>
#include <spikeservo/msg/EpisodeStatus.h>
#include <spikeservo/msg/Features.h>
#include <spikeservo/msg/SnnTelemetry.h>
#include <spikeservo/msg/SnnWeights.h>
#include <spikeservo/msg/SourceSelect.h>
#include <spikeservo/msg/SourceSwitch.h>
#include <spikeservo/msg/NodeStatus.h>
#include <spikeservo/msg/State.h>

#include <optional>

namespace spikeservo::msgs {

std::optional<CommandSource> source_from_wire(std::uint8_t value);
std::uint8_t source_to_wire(CommandSource source);

spikeservo::msg::Command to_msg(const VelocityCommand& c);
std::optional<VelocityCommand> from_msg(const spikeservo::msg::Command& m);
// In-place form for hot loops: reuses `out`'s storage.
void to_msg(const VelocityCommand& c, spikeservo::msg::Command& out);

spikeservo::msg::State to_msg(const VehicleState& s);
void to_msg(const VehicleState& s, spikeservo::msg::State& out);
std::optional<VehicleState> from_msg(const spikeservo::msg::State& m);

spikeservo::msg::EpisodeRequest to_msg(const EpisodeRequest& r);
std::optional<EpisodeRequest> from_msg(const spikeservo::msg::EpisodeRequest& m);

spikeservo::msg::EpisodeStatus to_msg(const EpisodeStatus& s);
std::optional<EpisodeStatus> from_msg(const spikeservo::msg::EpisodeStatus& m);

spikeservo::msg::SourceSelect to_msg(const SourceSelect& s);
std::optional<SourceSelect> from_msg(const spikeservo::msg::SourceSelect& m);

NodeReport from_msg(const spikeservo::msg::NodeStatus& m);

spikeservo::msg::SourceSwitch to_msg(const SourceSwitch& s);
// nullopt when a source value is unknown or a step is below -1.
std::optional<SourceSwitch> from_msg(const spikeservo::msg::SourceSwitch& m);

spikeservo::msg::Features to_msg(const FeatureVector& f);
FeatureVector from_msg(const spikeservo::msg::Features& m);

spikeservo::msg::SnnTelemetry to_msg(const SnnTelemetrySample& t);
SnnTelemetrySample from_msg(const spikeservo::msg::SnnTelemetry& m);

spikeservo::msg::SnnWeights to_msg(const SnnWeightsUpdate& w);
// The blob is copied as it is; its format and checksum are checked by the consumer (snn_core).
SnnWeightsUpdate from_msg(const spikeservo::msg::SnnWeights& m);

}  // namespace spikeservo::msgs
