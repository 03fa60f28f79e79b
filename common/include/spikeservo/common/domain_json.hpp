#pragma once
// JSON views of the domain types, one per type, with every number at full precision (it parses
// back to the same doubles). A State is the same object in `spikeservo episode --record` and on
// the viewer's /spikeservo/state channel; its first 13 names are those the Python environments'
// info uses.

#include "spikeservo/common/types.hpp"

#include <nlohmann/json.hpp>

namespace spikeservo {

// episode_id, step, sim_time_s, p_W, v_W, q_WB (w, x, y, z), omega_B, applied_v_W, active_source,
// terminal, crashed, out_of_bounds, watchdog; then applied_source, applied_yaw_rate_radps,
// motor_pwm, rotor_speed_radps, missed_deadlines, rejected_commands, episode_seed, episode_steps.
nlohmann::ordered_json state_json(const VehicleState& s);
// episode_id, step, source, v_W, yaw_rate_radps.
nlohmann::ordered_json command_json(const VelocityCommand& c);
// episode_id, step, o (q, dx, dy, s, gx, gy) and each by name, valid, visible, frames_since_seen,
// corners_px, compute_time_s.
nlohmann::ordered_json features_json(const FeatureVector& f);
// episode_id, step, mean_rate, spike_count, weights_version, v_cmd, compute_time_s.
nlohmann::ordered_json telemetry_json(const SnnTelemetrySample& t);
// episode_id, seed, event ("started", "finished"), outcome, reason, steps_completed, counters,
// times, final_p_W, final_v_W.
nlohmann::ordered_json episode_status_json(const EpisodeStatus& s);
// source, previous_source, episode_id, effective_step, requested_step, late, requested_by.
nlohmann::ordered_json source_switch_json(const SourceSwitch& s);
// node, pid, host, state (by name), episode_id, step, uptime_s, detail, endpoints.
nlohmann::ordered_json node_report_json(const NodeReport& n);

}  // namespace spikeservo
