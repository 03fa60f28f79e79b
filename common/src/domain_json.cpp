#include "spikeservo/common/domain_json.hpp"

namespace spikeservo {
namespace {

using oj = nlohmann::ordered_json;

oj v3(const Eigen::Vector3d& v) { return oj::array({v.x(), v.y(), v.z()}); }

template <class T, std::size_t N>
oj array(const std::array<T, N>& a) {
  oj out = oj::array();
  for (const T& x : a) out.push_back(x);
  return out;
}

}  // namespace

oj state_json(const VehicleState& s) {
  const auto& b = s.body;
  oj j;
  j["episode_id"] = s.episode_id;
  j["step"] = s.step;
  j["sim_time_s"] = s.sim_time_s;
  j["p_W"] = v3(b.p_W);
  j["v_W"] = v3(b.v_W);
  j["q_WB"] = {b.q_WB.w(), b.q_WB.x(), b.q_WB.y(), b.q_WB.z()};
  j["omega_B"] = v3(b.omega_B);
  j["applied_v_W"] = v3(s.applied_v_W);
  j["active_source"] = std::string(to_string(s.active_source));
  j["terminal"] = s.terminal;
  j["crashed"] = s.crashed;
  j["out_of_bounds"] = s.out_of_bounds;
  j["watchdog"] = s.watchdog_active;
  j["applied_source"] = std::string(to_string(s.applied_source));
  j["applied_yaw_rate_radps"] = s.applied_yaw_rate_radps;
  j["motor_pwm"] = array(s.motor_pwm);
  j["rotor_speed_radps"] = array(s.rotor_speed_radps);
  j["missed_deadlines"] = s.missed_deadlines;
  j["rejected_commands"] = s.rejected_commands;
  j["episode_seed"] = s.episode.seed;
  j["episode_steps"] = s.episode.num_steps;
  return j;
}

oj command_json(const VelocityCommand& c) {
  oj j;
  j["episode_id"] = c.episode_id;
  j["step"] = c.step;
  j["source"] = std::string(to_string(c.source));
  j["v_W"] = v3(c.v_W);
  j["yaw_rate_radps"] = c.yaw_rate_radps;
  return j;
}

oj features_json(const FeatureVector& f) {
  static constexpr std::array<const char*, 6> kNames{"q", "dx", "dy", "s", "gx", "gy"};
  oj j;
  j["episode_id"] = f.episode_id;
  j["step"] = f.step;
  j["o"] = array(f.o);
  for (std::size_t i = 0; i < kNames.size(); ++i) j[kNames[i]] = f.o[i];
  j["valid"] = f.valid;
  j["visible"] = f.visible;
  j["frames_since_seen"] = f.frames_since_seen;
  j["corners_px"] = array(f.corners_px);
  j["compute_time_s"] = f.compute_time_s;
  return j;
}

oj telemetry_json(const SnnTelemetrySample& t) {
  oj j;
  j["episode_id"] = t.episode_id;
  j["step"] = t.step;
  j["mean_rate"] = t.mean_rate;
  j["spike_count"] = t.spike_count;
  j["weights_version"] = t.weights_version;
  j["v_cmd"] = array(t.v_cmd);
  j["compute_time_s"] = t.compute_time_s;
  return j;
}

oj episode_status_json(const EpisodeStatus& s) {
  oj j;
  j["episode_id"] = s.episode_id;
  j["seed"] = s.seed;
  j["event"] = s.event == EpisodeEvent::Started ? "started" : "finished";
  j["outcome"] = std::string(to_string(s.outcome));
  j["reason"] = s.reason;
  j["steps_completed"] = s.steps_completed;
  j["missed_deadlines"] = s.missed_deadlines;
  j["rejected_commands"] = s.rejected_commands;
  j["sim_time_s"] = s.sim_time_s;
  j["wall_time_s"] = s.wall_time_s;
  j["physics_time_s"] = s.physics_time_s;
  j["final_p_W"] = v3(s.final_p_W);
  j["final_v_W"] = v3(s.final_v_W);
  return j;
}

oj source_switch_json(const SourceSwitch& s) {
  oj j;
  j["source"] = std::string(to_string(s.source));
  j["previous_source"] = std::string(to_string(s.previous_source));
  j["episode_id"] = s.episode_id;
  j["effective_step"] = s.effective_step;
  j["requested_step"] = s.requested_step;
  j["late"] = s.late;
  j["requested_by"] = s.requested_by;
  return j;
}

oj node_report_json(const NodeReport& n) {
  oj j;
  j["node"] = n.node;
  j["pid"] = n.pid;
  j["host"] = n.host;
  j["participant"] = n.participant;
  j["state"] = std::string(node_state_name(n.state));
  j["episode_id"] = n.episode_id;
  j["step"] = n.step;
  j["uptime_s"] = n.uptime_s;
  j["detail"] = n.detail;
  oj endpoints = oj::array();
  for (const auto& e : n.endpoints) {
    endpoints.push_back({{"topic", e.topic},
                         {"is_writer", e.is_writer},
                         {"matched", e.matched},
                         {"matched_participants", e.matched_participants}});
  }
  j["endpoints"] = std::move(endpoints);
  return j;
}

}  // namespace spikeservo
