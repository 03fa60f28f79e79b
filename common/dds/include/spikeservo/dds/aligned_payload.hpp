#pragma once
// A generated type (fastddsgen's <Type>PubSubType) whose serialized payloads are padded with zero
// bytes to a multiple of 4. Every Reader and Writer registers its type through it.
//
// Why: under DDS-Security payload protection (governance SIGN or ENCRYPT), Fast DDS 2.9.1 never
// decodes a sample whose serialized payload is not a multiple of 4 bytes long: the receiver logs
// "Error decoding encoded payload" and a reliable writer resends it forever. Measured with
// SourceSelect under spikeservo_secure: "cli:pid NNNNN" (38 bytes) never reached physics, so
// `spikeservo select` and up.sh's fly profiles failed, while 40 bytes arrived at once. (RTPS aligns
// each submessage to 4 bytes, and Fast DDS hands a receiver the payload with that alignment
// padding, eProsima/Fast-DDS#1363; the protected payload's trailer is then not where the decoder
// looks.) Padded here, the padding is part of what is protected. CDR readers ignore trailing bytes,
// and the encapsulation options' two low bits say how many there are (DDS-XTypes 1.3, 7.6.3.1.2).

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstdint>
#include <cstring>
#include <functional>

namespace spikeservo::dds {

template <class PubSubType>
class AlignedPayload final : public PubSubType {
 public:
  // The generated constructor already leaves room for the padding in the maximum size
  // ("possible submessage alignment").
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    if (!PubSubType::serialize(data, payload)) return false;
    const std::uint32_t padding = (4U - payload->length % 4U) % 4U;
    if (padding == 0) return true;
    if (payload->length + padding > payload->max_size || payload->length < 4) return false;
    std::memset(payload->data + payload->length, 0, padding);
    payload->data[3] = static_cast<unsigned char>((payload->data[3] & ~3U) | padding);
    payload->length += padding;
    return true;
  }
  // The payload Fast DDS allocates for a sample must hold the padding too.
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    return [size = PubSubType::getSerializedSizeProvider(data)]() -> std::uint32_t { return (size() + 3U) & ~3U; };
  }
};

}  // namespace spikeservo::dds
