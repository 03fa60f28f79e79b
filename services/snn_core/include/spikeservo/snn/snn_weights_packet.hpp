#pragma once
// Weights on the wire (the SnnWeights topic): a safetensors weights file plus a version and a
// zlib CRC-32. The learner and `spikeservo weights publish` pack; snn_inference unpacks, and a
// packet that fails any check is rejected whole, so the weights in use are never half-replaced.

#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"

#include <cstdint>
#include <span>
#include <string>

namespace spikeservo::snn {

// zlib's CRC-32 (the one gzip and PNG use).
std::uint32_t crc32_of(std::span<const std::uint8_t> bytes);

// `blob` must be an encoded weights file (encode_weights); it is not re-checked here.
SnnWeightsUpdate make_weights_packet(std::vector<std::uint8_t> blob, std::uint32_t version,
                                     std::uint32_t episodes_trained, std::string note);

// Checks version (> 0), format, CRC and the blob itself, then decodes it. With `expected`, the
// weights must be for that model (decode_weights). Throws CheckpointError naming the version and
// the first problem found.
SnnWeights unpack_weights_packet(const SnnWeightsUpdate& packet, const SnnModelConfig* expected = nullptr);

}  // namespace spikeservo::snn
