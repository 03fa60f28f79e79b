#include "spikeservo/physics/quadrotor_world.hpp"

#include <btBulletDynamicsCommon.h>

#ifndef BT_USE_DOUBLE_PRECISION
#error "spikeservo needs double-precision Bullet (pkg-config bullet-float64)"
#endif

namespace spikeservo::physics {

namespace {
btVector3 bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d eig(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
// Shapes are thin and contacts are an end-of-episode event: keep Bullet's margin negligible so a
// "contact" means touching, not being within the default 4 cm margin.
constexpr btScalar kMargin = 1e-4;
}  // namespace

// Immutable shapes live as long as the world; the dynamics pipeline is rebuilt on every reset.
struct QuadrotorWorld::Bullet {
  btDefaultCollisionConfiguration collision_config;
  btStaticPlaneShape floor_shape{btVector3(0, 0, 1), 0};
  std::unique_ptr<btBoxShape> board_shape;
  std::unique_ptr<btCylinderShapeZ> vehicle_shape;
  btVector3 vehicle_inertia{0, 0, 0};
  btTransform board_pose;

  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btDbvtBroadphase> broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  std::unique_ptr<btDiscreteDynamicsWorld> dynamics;
  std::unique_ptr<btDefaultMotionState> floor_motion, board_motion, vehicle_motion;
  std::unique_ptr<btRigidBody> floor, board, vehicle;

  void teardown() {
    if (dynamics) {
      for (btRigidBody* b : {vehicle.get(), board.get(), floor.get()}) {
        if (b != nullptr && b->isInWorld()) dynamics->removeRigidBody(b);
      }
    }
    vehicle.reset();
    board.reset();
    floor.reset();
    vehicle_motion.reset();
    board_motion.reset();
    floor_motion.reset();
    dynamics.reset();
    solver.reset();
    broadphase.reset();
    dispatcher.reset();
  }
  ~Bullet() { teardown(); }
};

QuadrotorWorld::QuadrotorWorld(const WorldConfig& world, const VehicleParams& vehicle, bool board_collides)
    : world_(world), vehicle_(vehicle), board_collides_(board_collides), bt_(std::make_unique<Bullet>()) {
  const MarkerConfig& m = world.marker;
  const double half_side = m.board_side_m() / 2.0;
  // Board box: local x = through the board, y/z = along its face. The printed face is at
  // center_W; the box extends behind it (away from the viewer).
  bt_->board_shape = std::make_unique<btBoxShape>(btVector3(m.board_thickness_m / 2.0, half_side, half_side));
  bt_->board_shape->setMargin(kMargin);
  const Eigen::Vector3d n = m.normal_W.normalized();
  const Eigen::Vector3d up = m.up_W.normalized();
  Eigen::Matrix3d R;
  R.col(0) = -n;  // local +x points into the board
  R.col(2) = up;
  R.col(1) = up.cross(-n);
  const Eigen::Vector3d center = m.center_W - n * (m.board_thickness_m / 2.0);
  btMatrix3x3 basis(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
  bt_->board_pose = btTransform(basis, bt(center));

  bt_->vehicle_shape = std::make_unique<btCylinderShapeZ>(
      btVector3(vehicle.collision_radius_m, vehicle.collision_radius_m, vehicle.collision_height_m / 2.0));
  bt_->vehicle_shape->setMargin(kMargin);
  bt_->vehicle_inertia = bt(vehicle.inertia_diag_kgm2);
  bt_->floor_shape.setMargin(kMargin);
  reset(InitialPose{{0.0, 0.0, 1.0}, 0.0});
}

QuadrotorWorld::~QuadrotorWorld() = default;

void QuadrotorWorld::reset(const InitialPose& pose) {
  Bullet& b = *bt_;
  b.teardown();
  b.dispatcher = std::make_unique<btCollisionDispatcher>(&b.collision_config);
  b.broadphase = std::make_unique<btDbvtBroadphase>();
  b.solver = std::make_unique<btSequentialImpulseConstraintSolver>();
  b.dynamics = std::make_unique<btDiscreteDynamicsWorld>(b.dispatcher.get(), b.broadphase.get(), b.solver.get(),
                                                         &b.collision_config);
  b.dynamics->setGravity(btVector3(0, 0, -world_.gravity_mps2));

  b.floor_motion = std::make_unique<btDefaultMotionState>(btTransform::getIdentity());
  b.floor = std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0, b.floor_motion.get(), &b.floor_shape));
  b.board_motion = std::make_unique<btDefaultMotionState>(b.board_pose);
  b.board = std::make_unique<btRigidBody>(
      btRigidBody::btRigidBodyConstructionInfo(0, b.board_motion.get(), b.board_shape.get()));

  const btTransform start(btQuaternion(btVector3(0, 0, 1), pose.yaw_rad), bt(pose.p_W));
  b.vehicle_motion = std::make_unique<btDefaultMotionState>(start);
  btRigidBody::btRigidBodyConstructionInfo info(vehicle_.mass_kg, b.vehicle_motion.get(), b.vehicle_shape.get(),
                                                b.vehicle_inertia);
  info.m_linearDamping = 0;   // drag is modelled explicitly
  info.m_angularDamping = 0;
  b.vehicle = std::make_unique<btRigidBody>(info);
  b.vehicle->setActivationState(DISABLE_DEACTIVATION);  // a hovering body must never fall asleep

  b.dynamics->addRigidBody(b.floor.get());
  if (board_collides_) b.dynamics->addRigidBody(b.board.get());
  b.dynamics->addRigidBody(b.vehicle.get());
  contact_ = Contact::None;
  read_body();
}

void QuadrotorWorld::step(const Eigen::Vector3d& force_B, const Eigen::Vector3d& torque_B, double dt_s) {
  Bullet& b = *bt_;
  const Eigen::Matrix3d R_WB = body_.q_WB.toRotationMatrix();
  b.vehicle->applyCentralForce(bt(R_WB * force_B));
  b.vehicle->applyTorque(bt(R_WB * torque_B));
  // maxSubSteps = 0: exactly one internal step of dt (the default would resample at 60 Hz).
  b.dynamics->stepSimulation(dt_s, 0);
  read_body();
  if (contact_ == Contact::None) detect_contact();
}

void QuadrotorWorld::read_body() {
  // getWorldTransform(), not the motion state: in fixed-step mode the latter lags one step.
  const btTransform& T = bt_->vehicle->getWorldTransform();
  const btQuaternion q = T.getRotation();
  body_.p_W = eig(T.getOrigin());
  body_.q_WB = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
  body_.v_W = eig(bt_->vehicle->getLinearVelocity());
  body_.omega_B = body_.q_WB.conjugate() * eig(bt_->vehicle->getAngularVelocity());
}

void QuadrotorWorld::detect_contact() {
  btDispatcher* d = bt_->dispatcher.get();
  for (int i = 0; i < d->getNumManifolds(); ++i) {
    const btPersistentManifold* m = d->getManifoldByIndexInternal(i);
    const btCollisionObject* a = m->getBody0();
    const btCollisionObject* c = m->getBody1();
    if (a != bt_->vehicle.get() && c != bt_->vehicle.get()) continue;
    const btCollisionObject* other = (a == bt_->vehicle.get()) ? c : a;
    for (int j = 0; j < m->getNumContacts(); ++j) {
      if (m->getContactPoint(j).getDistance() <= 0.0) {
        contact_ = other == bt_->board.get() ? Contact::Board : Contact::Floor;
        return;
      }
    }
  }
}

}  // namespace spikeservo::physics
