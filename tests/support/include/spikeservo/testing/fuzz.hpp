#pragma once
// Hostile input for fault tests: a seeded generator of the values that break code (NaN, ±Inf,
// huge, denormal, negative, extreme integers, random lengths) and a publisher that fills every
// field of every message type under idl/spikeservo/msg with them and sends thousands per topic.
// No global random state: everything comes from one std::mt19937_64 seeded by the test.

#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"

#include <spikeservo/msg/CameraImagePubSubTypes.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <spikeservo/msg/SnnTelemetryPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <array>
#include <bit>
#include <functional>
#include <memory>
#include <chrono>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

namespace spikeservo::testing {

// Options for a participant of the test's own on `domain` (hostile publishers, latched writers).
inline dds::ParticipantOptions participant_options(int domain, std::string name) {
  dds::ParticipantOptions o;
  o.domain_id = domain;
  o.name = std::move(name);
  return o;
}

class HostileValues {
 public:
  explicit HostileValues(std::uint64_t seed) : rng_(seed) {}

  // Half the time one of the values that break arithmetic, else any bit pattern or a plain number.
  double f64() {
    using L = std::numeric_limits<double>;
    static constexpr std::array<double, 16> special{L::quiet_NaN(), -L::quiet_NaN(), L::infinity(), -L::infinity(),
                                                    L::max(), L::lowest(), L::min(), -L::min(), L::denorm_min(),
                                                    -L::denorm_min(), 0.0, -0.0, 1e300, -1e300, 1e-300, 65536.0};
    switch (pick(4)) {
      case 0:
      case 1: return special[pick(special.size())];
      case 2: return std::bit_cast<double>(rng_());
      default: return std::uniform_real_distribution<double>(-10.0, 10.0)(rng_);
    }
  }
  float f32() {
    using L = std::numeric_limits<float>;
    static constexpr std::array<float, 12> special{L::quiet_NaN(), L::infinity(), -L::infinity(), L::max(),
                                                   L::lowest(), L::min(), L::denorm_min(), -L::denorm_min(),
                                                   0.0F, -0.0F, 1e30F, -1.0F};
    switch (pick(4)) {
      case 0:
      case 1: return special[pick(special.size())];
      case 2: return std::bit_cast<float>(static_cast<std::uint32_t>(rng_()));
      default: return std::uniform_real_distribution<float>(-2.0F, 2.0F)(rng_);
    }
  }
  // Unsigned: 0, 1, max, max - 1, max / 2 + 1, small, or anything.
  template <class U>
  U uint() {
    constexpr U max = std::numeric_limits<U>::max();
    switch (pick(6)) {
      case 0: return 0;
      case 1: return static_cast<U>(pick(8));
      case 2: return max;
      case 3: return static_cast<U>(max - 1);
      case 4: return static_cast<U>(max / 2 + 1);
      default: return static_cast<U>(rng_());
    }
  }
  std::int64_t i64() {
    using L = std::numeric_limits<std::int64_t>;
    switch (pick(6)) {
      case 0: return L::min();
      case 1: return L::max();
      case 2: return -1;
      case 3: return -2;
      case 4: return static_cast<std::int64_t>(pick(1000));
      default: return static_cast<std::int64_t>(rng_());
    }
  }
  bool boolean() { return pick(2) == 1; }
  // A length in [0, max]: often 0 or max, else uniform.
  std::size_t length(std::size_t max) {
    switch (pick(4)) {
      case 0: return 0;
      case 1: return max;
      default: return pick(max + 1);
    }
  }
  // Any non-NUL bytes (NUL would only shorten a bounded string), including invalid UTF-8.
  std::string text(std::size_t max) {
    std::string s(length(max), ' ');
    for (char& c : s) c = static_cast<char>(1 + pick(255));
    return s;
  }
  std::vector<std::uint8_t> bytes(std::size_t max) {
    std::vector<std::uint8_t> b(length(max));
    for (auto& x : b) x = static_cast<std::uint8_t>(rng_());
    return b;
  }
  std::size_t pick(std::size_t n) { return static_cast<std::size_t>(rng_() % n); }
  std::mt19937_64& rng() { return rng_; }

 private:
  std::mt19937_64 rng_;
};

// Fillers: every field of each wire type gets a hostile value.
namespace hostile {
namespace wire = spikeservo::msg;

// Half the time a valid Command_Constants::SOURCE_* (so the sample gets past the enum checks to
// the code behind them), else any byte.
inline std::uint8_t source(HostileValues& h) {
  return h.boolean() ? static_cast<std::uint8_t>(h.pick(4)) : h.uint<std::uint8_t>();
}
inline wire::Vector3 vec(HostileValues& h) {
  wire::Vector3 v;
  v.x(h.f64());
  v.y(h.f64());
  v.z(h.f64());
  return v;
}
template <std::size_t N>
std::array<double, N> f64s(HostileValues& h) {
  std::array<double, N> a{};
  for (auto& x : a) x = h.f64();
  return a;
}
template <std::size_t N>
std::array<float, N> f32s(HostileValues& h) {
  std::array<float, N> a{};
  for (auto& x : a) x = h.f32();
  return a;
}

inline void fill(wire::State& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.step(h.uint<std::uint32_t>());
  m.sim_time_s(h.f64());
  m.p_w(vec(h));
  m.v_w(vec(h));
  wire::Quaternion q;
  q.w(h.f64());
  q.x(h.f64());
  q.y(h.f64());
  q.z(h.f64());
  m.q_wb(q);
  m.omega_b(vec(h));
  m.active_source(source(h));
  m.applied_source(source(h));
  m.applied_v_w(vec(h));
  m.applied_yaw_rate_radps(h.f64());
  m.motor_pwm(f64s<4>(h));
  m.rotor_speed_radps(f64s<4>(h));
  m.terminal(h.pick(4) == 0);
  m.crashed(h.boolean());
  m.out_of_bounds(h.boolean());
  m.watchdog_active(h.boolean());
  m.missed_deadlines(h.uint<std::uint32_t>());
  m.rejected_commands(h.uint<std::uint32_t>());
}
inline void fill(wire::Command& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.step(h.uint<std::uint32_t>());
  m.source(source(h));
  m.v_w(vec(h));
  m.yaw_rate_radps(h.f64());
}
inline void fill(wire::Features& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.step(h.uint<std::uint32_t>());
  m.q(h.f32());
  m.dx(h.f32());
  m.dy(h.f32());
  m.s(h.f32());
  m.gx(h.f32());
  m.gy(h.f32());
  m.valid(h.boolean());
  m.visible(h.boolean());
  m.frames_since_seen(h.uint<std::uint32_t>());
  m.corners_px(f32s<8>(h));
  m.compute_time_s(h.f64());
}
inline void fill(wire::EpisodeRequest& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.seed(h.uint<std::uint64_t>());
  m.p0_w(vec(h));
  m.yaw0_rad(h.f64());
  m.num_steps(h.uint<std::uint32_t>());
  m.source(source(h));
  std::vector<std::uint8_t> schedule(h.length(4096));
  for (auto& s : schedule) s = source(h);
  m.source_schedule(std::move(schedule));
}
inline void fill(wire::EpisodeStatus& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.seed(h.uint<std::uint64_t>());
  m.event(h.uint<std::uint8_t>());
  m.outcome(h.uint<std::uint8_t>());
  m.reason(h.text(256));
  m.steps_completed(h.uint<std::uint32_t>());
  m.missed_deadlines(h.uint<std::uint32_t>());
  m.rejected_commands(h.uint<std::uint32_t>());
  m.sim_time_s(h.f64());
  m.wall_time_s(h.f64());
  m.physics_time_s(h.f64());
  m.final_p_w(vec(h));
  m.final_v_w(vec(h));
}
inline void fill(wire::SourceSelect& m, HostileValues& h) {
  m.source(source(h));
  m.episode_id(h.uint<std::uint32_t>());
  m.effective_step(h.i64());
  m.requested_by(h.text(64));
}
inline void fill(wire::SnnTelemetry& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.step(h.uint<std::uint32_t>());
  m.mean_rate(h.f32());
  m.spike_count(h.uint<std::uint32_t>());
  m.weights_version(h.uint<std::uint32_t>());
  m.v_cmd(f32s<3>(h));
  m.compute_time_s(h.f64());
}
inline void fill(wire::NodeStatus& m, HostileValues& h) {
  // The key: half impersonate a real service, the rest are random names (up to 64 bytes), more
  // than Fast DDS's default of 10 instances (the latched profiles make room for 256).
  static const std::array<std::string, 9> names{"physics", "expert", "camera", "snn_inference", "snn_learner", "cli", "",
                                                std::string(64, '\xff'), std::string("physics\x01\x7f", 9)};
  m.node(h.boolean() ? names[h.pick(names.size())] : "fuzz-" + std::to_string(h.pick(40)));
  m.pid(h.uint<std::uint32_t>());
  m.host(h.text(64));
  m.state(h.uint<std::uint8_t>());
  m.episode_id(h.uint<std::uint32_t>());
  m.step(h.uint<std::uint32_t>());
  m.uptime_s(h.f64());
  m.detail(h.text(256));
  std::vector<wire::EndpointStatus> endpoints(h.length(16));
  for (auto& e : endpoints) {
    e.topic(h.pick(2) == 0 ? dds::topic_name(dds::topics::kState.spec) : h.text(96));
    e.is_writer(h.boolean());
    e.matched(h.uint<std::uint32_t>());
  }
  m.endpoints(std::move(endpoints));
}
inline void fill(wire::CameraImage& m, HostileValues& h) {
  m.episode_id(h.uint<std::uint32_t>());
  m.step(h.uint<std::uint32_t>());
  m.width(h.uint<std::uint16_t>());
  m.height(h.uint<std::uint16_t>());
  m.row_stride(h.uint<std::uint32_t>());
  m.encoding(h.text(16));
  m.downsample(h.uint<std::uint16_t>());
  m.visible(h.boolean());
  m.corners_px(f32s<8>(h));
  m.data(h.bytes(16384));
}
// SnnWeights: random blobs, and (with a valid CRC, so the decoder is reached) mutations of
// `good`, a real safetensors file: truncated, bytes overwritten with hostile ones, header-length
// field replaced.
inline std::uint32_t crc32(const std::vector<std::uint8_t>& b) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (std::uint8_t x : b) {
    c ^= x;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320U & (0U - (c & 1U)));
  }
  return ~c;
}
inline void fill(wire::SnnWeights& m, HostileValues& h, const std::vector<std::uint8_t>& good) {
  m.version(h.uint<std::uint32_t>());
  m.format(h.uint<std::uint8_t>());
  m.episodes_trained(h.uint<std::uint32_t>());
  m.note(h.text(256));
  std::vector<std::uint8_t> blob;
  switch (good.empty() ? 0 : h.pick(4)) {
    case 0: blob = h.bytes(8192); break;
    case 1: blob.assign(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(h.pick(good.size()))); break;
    case 2:
      blob = good;
      for (std::size_t n = 1 + h.pick(8); n > 0; --n) blob[h.pick(std::min<std::size_t>(blob.size(), 4096))] = h.uint<std::uint8_t>();
      break;
    default: {
      blob = good;
      const std::uint64_t len = h.uint<std::uint64_t>();
      for (int k = 0; k < 8; ++k) blob[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(len >> (8 * k));
    }
  }
  m.crc32(h.pick(4) == 0 ? h.uint<std::uint32_t>() : crc32(blob));
  m.blob(std::move(blob));
}

}  // namespace hostile

// One participant with a writer on every topic, each with the QoS role the services use. It goes
// away (and with it every latched junk sample) when the storm is over.
class HostilePublisher {
 public:
  explicit HostilePublisher(int domain, std::uint64_t seed, std::vector<std::uint8_t> good_weights = {})
      : participant_(participant_options(domain, "spikeservo/hostile")), values_(seed), good_(std::move(good_weights)) {
    namespace t = dds::topics;
    namespace w = spikeservo::msg;
    add("state", t::kState);
    add("command", t::kCommand);
    add("features", t::kFeatures);
    add("snn_telemetry", t::kSnnTelemetry);
    add("camera_image", t::kCameraImage);
    add("episode_request", t::kEpisodeRequest);
    add("episode_status", t::kEpisodeStatus);
    add("source_select", t::kSourceSelect);
    add("node_status", t::kNodeStatus);
    add("snn_weights", t::kSnnWeights, [this](w::SnnWeights& m) { hostile::fill(m, values_, good_); });
  }

  // Publishes `n` hostile samples on `topic` (a key of topics()), in batches acknowledged by
  // every matched reader, so that readers see them rather than the writer's history dropping them.
  // Returns the samples DDS accepted, or 0 if no service's reader matched or the readers did not
  // acknowledge them all: a storm nobody received must not pass for one that was survived.
  std::size_t storm(const std::string& topic, std::size_t n) {
    const auto it = storms_.find(topic);
    if (it == storms_.end()) return 0;
    return it->second(n);
  }
  static std::vector<std::string> topics() {
    return {"state", "command", "features", "snn_telemetry", "camera_image", "episode_request", "episode_status",
            "source_select", "snn_weights", "node_status"};
  }
  HostileValues& values() { return values_; }

 private:
  template <class PubSubType, class Fill>
  void add(const std::string& name, const dds::Topic<PubSubType>& topic, Fill fill) {
    auto writer = std::make_shared<dds::Writer<PubSubType>>(participant_, topic);
    storms_[name] = [writer, fill](std::size_t n) {
      // Waits sized for the suite's shared cores, not for an idle machine.
      if (!writer->wait_for_matched(1, std::chrono::milliseconds(30000))) return std::size_t{0};
      std::size_t written = 0;
      typename PubSubType::type m;
      for (std::size_t i = 0; i < n; ++i) {
        fill(m);
        written += writer->write(m) ? 1 : 0;
        if (i % 100 == 99) writer->wait_for_acknowledgments(std::chrono::milliseconds(10000));
      }
      return writer->wait_for_acknowledgments(std::chrono::milliseconds(30000)) ? written : std::size_t{0};
    };
  }
  template <class PubSubType>
  void add(const std::string& name, const dds::Topic<PubSubType>& topic) {
    add(name, topic, [this](typename PubSubType::type& m) { hostile::fill(m, values_); });
  }

  dds::Participant participant_;
  HostileValues values_;
  std::vector<std::uint8_t> good_;
  std::map<std::string, std::function<std::size_t(std::size_t)>> storms_;

};

}  // namespace spikeservo::testing
