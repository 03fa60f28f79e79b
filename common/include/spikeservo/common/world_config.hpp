#pragma once
// The world description shared by physics, camera, expert and the operator CLI
// (deploy/config/world.yaml). Immutable once loaded. Frames: docs/frames.md.

#include "spikeservo/common/config.hpp"

#include <Eigen/Core>

#include <string>

namespace spikeservo {

struct MarkerConfig {
  // Defaults from the seed paper, section 3: marker at [2.2, 0, 0.8] m, facing the start area (-x).
  Eigen::Vector3d center_W{2.2, 0.0, 0.8};   // centre of the printed marker [m]
  Eigen::Vector3d normal_W{-1.0, 0.0, 0.0};  // outward normal of the printed face (toward the viewer)
  Eigen::Vector3d up_W{0.0, 0.0, 1.0};       // direction of the marker's top edge in W
  std::string dictionary = "DICT_4X4_50";
  int id = 0;
  double side_m = 0.2;              // side of the black marker square [m]
  double quiet_zone_m = 0.05;       // white border around it on the board [m]
  double board_thickness_m = 0.01;  // the board's depth behind the face [m]

  template <class V>
  void visit(V& v) {
    v("center_W", center_W);
    v("normal_W", normal_W);
    v("up_W", up_W);
    v("dictionary", dictionary);
    v("id", id);
    v("side_m", side_m);
    v("quiet_zone_m", quiet_zone_m);
    v("board_thickness_m", board_thickness_m);
  }
  void validate(const config::Checker& at) const;
  [[nodiscard]] double board_side_m() const { return side_m + 2.0 * quiet_zone_m; }
};

// Axis-aligned box the vehicle must stay inside; leaving it ends the episode.
struct BoundsConfig {
  Eigen::Vector3d min_W{-3.5, -2.5, -0.5};
  Eigen::Vector3d max_W{3.5, 2.5, 3.0};

  template <class V>
  void visit(V& v) {
    v("min_W", min_W);
    v("max_W", max_W);
  }
  void validate(const config::Checker& at) const;
  [[nodiscard]] bool contains(const Eigen::Vector3d& p_W) const {
    return (p_W.array() >= min_W.array()).all() && (p_W.array() <= max_W.array()).all();
  }
};

struct TaskConfig {
  // Seed paper, section 3: target p* = [2.0, 0, 0.8] m; initial positions sampled uniformly from
  // x0 in [-2, 0], y0 in [-1, 1], z0 in [0.75, 0.95] m.
  Eigen::Vector3d target_W{2.0, 0.0, 0.8};
  Eigen::Vector3d initial_min_W{-2.0, -1.0, 0.75};
  Eigen::Vector3d initial_max_W{0.0, 1.0, 0.95};

  template <class V>
  void visit(V& v) {
    v("target_W", target_W);
    v("initial_min_W", initial_min_W);
    v("initial_max_W", initial_max_W);
  }
  void validate(const config::Checker& at) const;
};

struct WorldConfig {
  double gravity_mps2 = 9.81;
  MarkerConfig marker;
  BoundsConfig bounds;
  TaskConfig task;

  template <class V>
  void visit(V& v) {
    v("gravity_mps2", gravity_mps2);
    v("marker", marker);
    v("bounds", bounds);
    v("task", task);
  }
  void validate(const config::Checker& at) const;
};

}  // namespace spikeservo
