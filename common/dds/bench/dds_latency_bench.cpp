// DDS hop latency between two processes: this one sends a Command, a child process (this binary
// run with --pong) echoes it back, and half the round trip is one hop. Same message type and QoS
// as the lockstep topics. Reports median and p99 per transport profile.
#include "spikeservo/common/process_tuning.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/shutdown_signal.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/testing/domain_lease.hpp"

#include <benchmark/benchmark.h>
#include <signal.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

namespace spikeservo {
namespace {

namespace wire = spikeservo::msg;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const char* g_self = nullptr;

dds::ParticipantOptions options(int domain, const std::string& profile, const char* name) {
  dds::ParticipantOptions o;
  o.domain_id = domain;
  o.profile = profile;
  o.name = name;
  return o;
}

int pong(int domain, const std::string& profile) {
  dds::ShutdownSignal shutdown;
  dds::Participant p(options(domain, profile, "bench/pong"));
  dds::Reader<wire::CommandPubSubType> in(p, "rt/bench/ping", dds::qos::kStream);
  dds::Writer<wire::CommandPubSubType> out(p, "rt/bench/pong", dds::qos::kStream);
  dds::WaitSet ws;
  ws.attach(in.data_condition()).attach(shutdown.guard());
  wire::Command m;
  while (!shutdown.requested()) {
    ws.wait(200ms);
    while (in.take(m)) out.write(m);
  }
  return 0;
}

void BM_DdsRoundTrip(benchmark::State& state, const std::string& profile) {
  testing::DomainLease lease;
  const pid_t child = fork();
  if (child == 0) {
    execl(g_self, g_self, "--pong", std::to_string(lease.id()).c_str(), profile.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  {
    dds::Participant p(options(lease.id(), profile, "bench/ping"));
    dds::Writer<wire::CommandPubSubType> out(p, "rt/bench/ping", dds::qos::kStream);
    dds::Reader<wire::CommandPubSubType> in(p, "rt/bench/pong", dds::qos::kStream);
    dds::WaitSet ws;
    ws.attach(in.data_condition());
    out.wait_for_matched(1, 10s);
    in.wait_for_matched(1, 10s);
    std::this_thread::sleep_for(300ms);  // let the peer finish matching both ways
    wire::Command m, back;
    std::vector<double> rtt_us;
    rtt_us.reserve(1 << 16);
    std::uint32_t seq = 0;
    for (auto _ : state) {
      m.step(++seq);
      const auto t0 = Clock::now();
      out.write(m);
      for (;;) {
        if (in.take(back) && back.step() == seq) break;
        ws.wait(1s);
      }
      const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      rtt_us.push_back(us);
      state.SetIterationTime(us * 1e-6);
    }
    std::sort(rtt_us.begin(), rtt_us.end());
    auto pct = [&](double q) { return rtt_us[static_cast<std::size_t>(q * static_cast<double>(rtt_us.size() - 1))]; };
    state.counters["rtt_median_us"] = pct(0.5);
    state.counters["rtt_p99_us"] = pct(0.99);
    state.counters["hop_median_us"] = pct(0.5) / 2.0;
    state.counters["hop_p99_us"] = pct(0.99) / 2.0;
  }
  kill(child, SIGTERM);
  waitpid(child, nullptr, 0);
}
BENCHMARK_CAPTURE(BM_DdsRoundTrip, shm, std::string("spikeservo_local"))->UseManualTime()->Unit(benchmark::kMicrosecond)->MinTime(3.0);
BENCHMARK_CAPTURE(BM_DdsRoundTrip, udp_loopback, std::string("spikeservo_loopback_udp"))->UseManualTime()->Unit(benchmark::kMicrosecond)->MinTime(3.0);

}  // namespace
}  // namespace spikeservo

int main(int argc, char** argv) {
  spikeservo::keep_heap_resident();
  spikeservo::g_self = argv[0];
  if (argc == 4 && std::strcmp(argv[1], "--pong") == 0) return spikeservo::pong(std::atoi(argv[2]), argv[3]);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
