#pragma once
// The Bullet world: gravity, a floor, the marker board as a static box, and the vehicle as one
// rigid body. Double precision (bullet-float64), fixed 1 kHz steps.
//
// The world description is immutable; reset() rebuilds the dynamics world from it, so an episode
// never inherits solver caches or contact history from the one before (bit-identical episodes
// regardless of what ran earlier in the process).

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/physics/vehicle_params.hpp"

#include <memory>

namespace spikeservo::physics {

enum class Contact : std::uint8_t { None = 0, Floor = 1, Board = 2 };

class QuadrotorWorld {
 public:
  // board_collides = false leaves the board out of the dynamics: it is then only a picture the
  // camera sees, as a marker floating in the air would be.
  QuadrotorWorld(const WorldConfig& world, const VehicleParams& vehicle, bool board_collides = true);
  ~QuadrotorWorld();
  QuadrotorWorld(const QuadrotorWorld&) = delete;
  QuadrotorWorld& operator=(const QuadrotorWorld&) = delete;

  // Places the vehicle at the pose, level, at rest.
  void reset(const InitialPose& pose);
  // Applies a body-frame force and torque (about the centre of mass) for one step of dt, plus
  // gravity, then integrates. Updates the contact flag.
  void step(const Eigen::Vector3d& force_B, const Eigen::Vector3d& torque_B, double dt_s);

  [[nodiscard]] const BodyState& body() const { return body_; }
  // The first obstacle the vehicle touched since reset(), if any.
  [[nodiscard]] Contact contact() const { return contact_; }

 private:
  struct Bullet;
  void read_body();
  void detect_contact();

  const WorldConfig& world_;
  const VehicleParams& vehicle_;
  bool board_collides_;
  std::unique_ptr<Bullet> bt_;
  BodyState body_;
  Contact contact_ = Contact::None;
};

}  // namespace spikeservo::physics
