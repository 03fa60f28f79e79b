#include "spikeservo/common/world_config.hpp"

namespace spikeservo {

void MarkerConfig::validate(const config::Checker& at) const {
  at.require(normal_W.allFinite() && normal_W.norm() > 1e-9, "normal_W", "must be a non-zero vector");
  at.require(up_W.allFinite() && up_W.norm() > 1e-9, "up_W", "must be a non-zero vector");
  at.require(std::abs(normal_W.normalized().dot(up_W.normalized())) < 1e-6, "up_W",
             "must be perpendicular to normal_W");
  at.require(center_W.allFinite(), "center_W", "must be finite");
  at.require(dictionary == "DICT_4X4_50", "dictionary", "only DICT_4X4_50 is supported");
  at.in_range("id", id, 0, 49);
  at.in_range("side_m", side_m, 0.01, 5.0);
  at.non_negative("quiet_zone_m", quiet_zone_m);
  at.in_range("board_thickness_m", board_thickness_m, 1e-4, 1.0);
}

void BoundsConfig::validate(const config::Checker& at) const {
  at.require((min_W.array() < max_W.array()).all(), "max_W", "must exceed min_W on every axis");
}

void TaskConfig::validate(const config::Checker& at) const {
  at.require((initial_min_W.array() <= initial_max_W.array()).all(), "initial_max_W",
             "must be >= initial_min_W on every axis");
}

void WorldConfig::validate(const config::Checker& at) const {
  at.in_range("gravity_mps2", gravity_mps2, 0.0, 100.0);
  marker.validate(at.at("marker"));
  bounds.validate(at.at("bounds"));
  task.validate(at.at("task"));
  at.require(bounds.contains(task.target_W), "task.target_W", "must lie inside bounds");
  at.require(bounds.contains(task.initial_min_W) && bounds.contains(task.initial_max_W),
             "task.initial_min_W", "the initial-pose box must lie inside bounds");
  at.require(bounds.contains(marker.center_W), "marker.center_W", "must lie inside bounds");
}

}  // namespace spikeservo
