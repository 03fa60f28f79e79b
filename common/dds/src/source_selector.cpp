#include "spikeservo/dds/source_selector.hpp"

#include "spikeservo/dds/shutdown_signal.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <random>

namespace spikeservo::dds {

SourceSelector::SourceSelector(Participant& participant, std::string_view ns)
    : select_writer_(participant, topics::kSourceSelect, ns),
      switch_reader_(participant, topics::kSourceSwitch, ns, qos::kEvents) {}

std::string SourceSelector::unique_tag(std::string_view who) {
  // pid and counter tell this process's requests apart; the nonce, a reused pid's from an earlier
  // process's answers still in the events history.
  static const std::uint32_t nonce = std::random_device{}();
  static std::atomic<std::uint32_t> next{1};
  return fmt::format("{}:pid {} {:08x} #{}", who, getpid(), nonce, next.fetch_add(1));
}

bool SourceSelector::wait_for_physics(std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!select_writer_.wait_for_matched(1, timeout)) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
  return switch_reader_.wait_for_matched(1, std::max(left, std::chrono::milliseconds(1)));
}

bool SourceSelector::send(const SourceSelect& select) { return select_writer_.write(msgs::to_msg(select)); }

void SourceSelector::take_switches(const std::function<void(const SourceSwitch&)>& on_switch) {
  spikeservo::msg::SourceSwitch m;
  while (switch_reader_.take(m)) {
    if (auto s = msgs::from_msg(m)) on_switch(*s);
  }
}

std::optional<SourceSwitch> SourceSelector::wait_for_switch(std::string_view requested_by,
                                                            std::chrono::milliseconds timeout,
                                                            ShutdownSignal* shutdown) {
  WaitSet ws;
  ws.attach(switch_reader_.data_condition());
  if (shutdown != nullptr) ws.attach(shutdown->guard());
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::optional<SourceSwitch> found;
  while (!found && std::chrono::steady_clock::now() < deadline && (shutdown == nullptr || !shutdown->requested())) {
    ws.wait_until(deadline);
    take_switches([&](const SourceSwitch& s) {
      if (!found && s.requested_by == requested_by) found = s;
    });
  }
  return found;
}

}  // namespace spikeservo::dds
