#include "spikeservo/snn/snn_weights_packet.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <limits>

namespace spikeservo::snn {

std::uint32_t crc32_of(std::span<const std::uint8_t> bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths; feed large buffers in chunks.
  constexpr std::size_t kChunk = std::numeric_limits<uInt>::max();
  for (std::size_t off = 0; off < bytes.size(); off += kChunk) {
    const std::size_t n = std::min(kChunk, bytes.size() - off);
    crc = crc32(crc, bytes.data() + off, static_cast<uInt>(n));
  }
  return static_cast<std::uint32_t>(crc);
}

SnnWeightsUpdate make_weights_packet(std::vector<std::uint8_t> blob, std::uint32_t version,
                                     std::uint32_t episodes_trained, std::string note) {
  SnnWeightsUpdate p;
  p.version = version;
  p.format = SnnWeightsUpdate::kFormatSafetensors;
  p.crc32 = crc32_of(blob);
  p.episodes_trained = episodes_trained;
  p.note = std::move(note);
  p.blob = std::move(blob);
  return p;
}

SnnWeights unpack_weights_packet(const SnnWeightsUpdate& packet, const SnnModelConfig* expected) {
  const std::string source = fmt::format("SnnWeights version {}", packet.version);
  if (packet.version == 0) throw CheckpointError(source + ": version 0 is reserved (never published)");
  if (packet.format != SnnWeightsUpdate::kFormatSafetensors) {
    throw CheckpointError(fmt::format("{}: unknown format {} (expected {} = safetensors)", source, packet.format,
                                      SnnWeightsUpdate::kFormatSafetensors));
  }
  if (packet.blob.empty()) throw CheckpointError(source + ": empty blob");
  const std::uint32_t crc = crc32_of(packet.blob);
  if (crc != packet.crc32) {
    throw CheckpointError(fmt::format("{}: CRC-32 mismatch (message says {:08x}, blob of {} bytes has {:08x})", source,
                                      packet.crc32, packet.blob.size(), crc));
  }
  return decode_weights(packet.blob, source, expected);
}

}  // namespace spikeservo::snn
