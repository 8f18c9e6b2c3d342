// Built as C++17: Simbody 3.7's headers do not compile as C++20 (see simbody_mirror.h).
#include "tests/simbody/simbody_mirror.h"

#include <Simbody.h>

#include <cmath>
#include <vector>

#include "fast/core/error.h"
#include "fast/math/rotation.h"

namespace fast::simbody_mirror {

using dynamics::JointType;
using math::Mat3;
using math::Vec3;

namespace {

SimTK::Vec3 ToSimTK(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

Vec3 FromSimTK(const SimTK::Vec3& v) {
  return {v[0], v[1], v[2]};
}

SimTK::Rotation ToSimTK(const Mat3& R) {
  SimTK::Mat33 m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m(i, j) = R(i, j);
  }
  return SimTK::Rotation(m, true);  // FAST rotations are orthonormal to round-off
}

Mat3 FromSimTK(const SimTK::Rotation& R) {
  const SimTK::Mat33& m = R.asMat33();
  Mat3 out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out(i, j) = m(i, j);
  }
  return out;
}

SimTK::Transform ToSimTK(const math::Transform& T) {
  return {ToSimTK(T.R), ToSimTK(T.p)};
}

// Maps F.x to F.z: the columns are the rotated frame's axes, x' = z, y' = x, z' = y.
Mat3 XToZ() {
  Mat3 R;
  R << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  return R;
}

Mat3 JointRotation(const dynamics::State& s, const dynamics::Body& b) {
  const double* q = s.q.data() + b.q_index;
  const math::Vec4 quat(q[0], q[1], q[2], q[3]);
  return math::QuatToRot(quat / quat.norm());
}

math::Vec6 FromSimTK(const SimTK::SpatialVec& v) {
  math::Vec6 out;
  out << v[0][0], v[0][1], v[0][2], v[1][0], v[1][1], v[1][2];
  return out;
}

}  // namespace

struct Mirror::Impl {
  explicit Impl(const dynamics::Model& m)
      : model(m), matter(system), forces(system), discrete(forces, matter) {}

  const dynamics::Model& model;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter;
  SimTK::GeneralForceSubsystem forces;
  SimTK::Force::DiscreteForces discrete;
  std::vector<SimTK::MobilizedBody> mobods;  // FAST body i -> Simbody body
  std::vector<int> q_index, u_index;         // first Simbody q and u of each body
  std::vector<int> quat_q;                   // Simbody q index of every quaternion
  SimTK::State state;
  SimTK::Vector mobility_forces;
  SimTK::Vector_<SimTK::SpatialVec> body_forces;
  SimTK::Vector q0, u0, dq, du, qn, un;  // RK4 scratch
};

Mirror::Mirror(const dynamics::Model& model) : impl_(std::make_unique<Impl>(model)) {
  Impl& I = *impl_;
  const dynamics::Environment& env = model.environment();
  FAST_CHECK(env.kind != dynamics::Environment::Kind::kCentralBody,
             "mirror: central-body gravity not mirrored");
  if (env.kind == dynamics::Environment::Kind::kUniform) {
    SimTK::Force::UniformGravity(I.forces, I.matter, ToSimTK(env.g_W));
  }
  I.mobods.reserve(model.num_bodies());
  for (int i = 0; i < model.num_bodies(); ++i) {
    const dynamics::Body& b = model.body(i);
    FAST_CHECK(b.n_modes == 0, "mirror: flexible bodies are not mirrored");
    FAST_CHECK(!b.prescribed, "mirror: prescribed joints are not mirrored");
    // Simbody wants the inertia about the body origin: parallel-axis shift from the COM.
    const Vec3& c = b.com;
    const Mat3 I_o = b.inertia_com + b.mass * (c.squaredNorm() * Mat3::Identity() - c * c.transpose());
    const SimTK::Inertia inertia(I_o(0, 0), I_o(1, 1), I_o(2, 2), I_o(0, 1), I_o(0, 2), I_o(1, 2));
    const SimTK::Body::Rigid body(SimTK::MassProperties(b.mass, ToSimTK(c), inertia));

    math::Transform T_PF = b.parent < 0 ? b.T_WF : model.node(b.parent_node).T_BN;
    math::Transform T_BM = b.T_MB.Inverse();
    SimTK::MobilizedBody& parent = b.parent < 0 ? I.matter.updGround() : I.mobods[b.parent];
    switch (b.joint) {
      case JointType::kPin:
        I.mobods.push_back(SimTK::MobilizedBody::Pin(parent, ToSimTK(T_PF), body, ToSimTK(T_BM)));
        break;
      case JointType::kSlider:
        T_PF.R = T_PF.R * XToZ();
        T_BM.R = T_BM.R * XToZ();
        I.mobods.push_back(SimTK::MobilizedBody::Slider(parent, ToSimTK(T_PF), body, ToSimTK(T_BM)));
        break;
      case JointType::kBall:
        I.mobods.push_back(SimTK::MobilizedBody::Ball(parent, ToSimTK(T_PF), body, ToSimTK(T_BM)));
        break;
      case JointType::kFree:
        I.mobods.push_back(SimTK::MobilizedBody::Free(parent, ToSimTK(T_PF), body, ToSimTK(T_BM)));
        break;
      default:
        FAST_CHECK(false, "mirror: only pin, slider, ball and free joints are mirrored");
    }
  }
  I.system.realizeTopology();
  I.state = I.system.getDefaultState();
  I.system.realizeModel(I.state);
  for (int i = 0; i < model.num_bodies(); ++i) {
    I.q_index.push_back(I.mobods[i].getFirstQIndex(I.state));
    I.u_index.push_back(I.mobods[i].getFirstUIndex(I.state));
    const JointType t = model.body(i).joint;
    if (t == JointType::kBall || t == JointType::kFree) I.quat_q.push_back(I.q_index.back());
  }
  FAST_CHECK(I.state.getNU() == model.nu() && I.state.getNQ() == model.nq(),
             "mirror: coordinate counts differ");
  I.mobility_forces.resize(I.state.getNU());
  I.mobility_forces = 0;
  I.body_forces.resize(I.matter.getNumBodies());
}

Mirror::~Mirror() = default;

const dynamics::Model& Mirror::model() const {
  return impl_->model;
}

void Mirror::SetState(const dynamics::State& s) {
  Impl& I = *impl_;
  SimTK::Vector& q = I.state.updQ();
  SimTK::Vector& u = I.state.updU();
  for (int i = 0; i < I.model.num_bodies(); ++i) {
    const dynamics::Body& b = I.model.body(i);
    const int qs = I.q_index[i], us = I.u_index[i];
    for (int k = 0; k < b.nq_joint; ++k) q[qs + k] = s.q[b.q_index + k];
    const double* uf = s.u.data() + b.u_index;
    if (b.joint == JointType::kBall || b.joint == JointType::kFree) {
      const Mat3 R = JointRotation(s, b);
      for (int blk = 0; blk < b.nu_joint; blk += 3) {
        const Vec3 v = R * Vec3(uf[blk], uf[blk + 1], uf[blk + 2]);
        for (int k = 0; k < 3; ++k) u[us + blk + k] = v[k];
      }
    } else {
      for (int k = 0; k < b.nu_joint; ++k) u[us + k] = uf[k];
    }
  }
}

void Mirror::GetState(dynamics::State& s) const {
  const Impl& I = *impl_;
  const SimTK::Vector& q = I.state.getQ();
  const SimTK::Vector& u = I.state.getU();
  for (int i = 0; i < I.model.num_bodies(); ++i) {
    const dynamics::Body& b = I.model.body(i);
    const int qs = I.q_index[i], us = I.u_index[i];
    for (int k = 0; k < b.nq_joint; ++k) s.q[b.q_index + k] = q[qs + k];
    double* uf = s.u.data() + b.u_index;
    if (b.joint == JointType::kBall || b.joint == JointType::kFree) {
      const Mat3 Rt = JointRotation(s, b).transpose();
      for (int blk = 0; blk < b.nu_joint; blk += 3) {
        const Vec3 v = Rt * Vec3(u[us + blk], u[us + blk + 1], u[us + blk + 2]);
        for (int k = 0; k < 3; ++k) uf[blk + k] = v[k];
      }
    } else {
      for (int k = 0; k < b.nu_joint; ++k) uf[k] = u[us + k];
    }
  }
}

void Mirror::SetLoads(const dynamics::Loads& loads) {
  Impl& I = *impl_;
  I.system.realize(I.state, SimTK::Stage::Position);
  // Generalised forces: tau_S = R_FM tau_F per 3-block for ball and free (power is invariant).
  for (int i = 0; i < I.model.num_bodies(); ++i) {
    const dynamics::Body& b = I.model.body(i);
    const double* tf = loads.tau.data() + b.u_index;
    const int us = I.u_index[i];
    if (b.joint == JointType::kBall || b.joint == JointType::kFree) {
      const Mat3 R = FromSimTK(I.mobods[i].getMobilizerTransform(I.state).R());
      for (int blk = 0; blk < b.nu_joint; blk += 3) {
        const Vec3 t = R * Vec3(tf[blk], tf[blk + 1], tf[blk + 2]);
        for (int k = 0; k < 3; ++k) I.mobility_forces[us + blk + k] = t[k];
      }
    } else {
      for (int k = 0; k < b.nu_joint; ++k) I.mobility_forces[us + k] = tf[k];
    }
  }
  // Node wrenches, resolved with Simbody's own body poses, applied at the node origin.
  I.body_forces = SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0));
  for (int k = 0; k < static_cast<int>(I.model.nodes().size()); ++k) {
    const dynamics::Node& nd = I.model.node(k);
    const SimTK::MobilizedBody& mb = I.mobods[nd.body];
    const Mat3 R_GB = FromSimTK(mb.getBodyRotation(I.state));
    const Mat3 R_GN = R_GB * nd.T_BN.R;
    const dynamics::Vec6 &wn = loads.wrench_N[k], &wb = loads.wrench_B[k], &ww = loads.wrench_W[k];
    const Vec3 torque = R_GN * wn.head<3>() + R_GB * wb.head<3>() + ww.head<3>();
    const Vec3 force = R_GN * wn.tail<3>() + R_GB * wb.tail<3>() + ww.tail<3>();
    const Vec3 r_G = R_GB * nd.T_BN.p;  // node origin from the body origin, ground axes
    SimTK::SpatialVec& f = I.body_forces[mb.getMobilizedBodyIndex()];
    f[0] += ToSimTK(Vec3(torque + r_G.cross(force)));
    f[1] += ToSimTK(force);
  }
  I.discrete.setAllMobilityForces(I.state, I.mobility_forces);
  I.discrete.setAllBodyForces(I.state, I.body_forces);
}

void Mirror::RealizeAcceleration() {
  impl_->system.realize(impl_->state, SimTK::Stage::Acceleration);
}

void Mirror::InvalidatePositions() {
  (void)impl_->state.updQ();  // what writing a new q does: Position and every later stage are stale
}

void Mirror::UdotSimbody(Eigen::VectorXd& udot) const {
  const Impl& I = *impl_;
  const SimTK::Vector& ud = I.state.getUDot();
  udot.resize(I.model.nu());
  for (int i = 0; i < I.model.num_bodies(); ++i) {
    const dynamics::Body& b = I.model.body(i);
    for (int k = 0; k < b.nu_joint; ++k) udot[b.u_index + k] = ud[I.u_index[i] + k];
  }
}

void Mirror::UdotInFastConvention(const dynamics::State& s, Eigen::VectorXd& udot) const {
  UdotSimbody(udot);
  for (const dynamics::Body& b : impl_->model.bodies()) {
    if (b.joint != JointType::kBall && b.joint != JointType::kFree) continue;
    const Mat3 Rt = JointRotation(s, b).transpose();
    auto ud = udot.segment(b.u_index, b.nu_joint);
    ud.head<3>() = (Rt * ud.head<3>()).eval();
    if (b.joint == JointType::kFree) {
      // v_S = R v_F  =>  vdot_F = R^T vdot_S - w_F x v_F.
      const Vec3 w_F(s.u.segment<3>(b.u_index));
      const Vec3 v_F(s.u.segment<3>(b.u_index + 3));
      ud.tail<3>() = (Rt * ud.tail<3>() - w_F.cross(v_F)).eval();
    }
  }
}

void Mirror::FastUdotToSimbody(const dynamics::Model& m, const dynamics::State& s,
                               const Eigen::VectorXd& udot_fast, Eigen::VectorXd& udot_simbody) {
  udot_simbody = udot_fast;
  for (const dynamics::Body& b : m.bodies()) {
    if (b.joint != JointType::kBall && b.joint != JointType::kFree) continue;
    const Mat3 R = JointRotation(s, b);
    auto ud = udot_simbody.segment(b.u_index, b.nu_joint);
    ud.head<3>() = (R * ud.head<3>()).eval();
    if (b.joint == JointType::kFree) {
      const Vec3 w_F(s.u.segment<3>(b.u_index));
      const Vec3 v_F(s.u.segment<3>(b.u_index + 3));
      ud.tail<3>() = (R * (ud.tail<3>() + w_F.cross(v_F))).eval();
    }
  }
}

math::Transform Mirror::BodyPose(int i) const {
  const SimTK::Transform& X = impl_->mobods[i].getBodyTransform(impl_->state);
  return {FromSimTK(X.R()), FromSimTK(X.p())};
}

math::Vec6 Mirror::BodyVelocity(int i) const {
  return FromSimTK(impl_->mobods[i].getBodyVelocity(impl_->state));
}

math::Vec6 Mirror::BodyAcceleration(int i) const {
  return FromSimTK(impl_->mobods[i].getBodyAcceleration(impl_->state));
}

void Mirror::Rk4Step(double dt) {
  Impl& I = *impl_;
  SimTK::State& st = I.state;
  const int nq = st.getNQ(), nu = st.getNU();
  I.q0 = st.getQ();
  I.u0 = st.getU();
  I.dq.resize(nq);
  I.du.resize(nu);
  I.qn.resize(nq);
  I.un.resize(nu);
  // Stage k: derivative at (q0 + c_k dt k_{k-1}); accumulate with weights 1, 2, 2, 1. Plain loops,
  // so Simbody pays for no vector temporaries.
  const double c[4] = {0.0, 0.5, 0.5, 1.0};
  const double w[4] = {1.0, 2.0, 2.0, 1.0};
  for (int k = 0; k < 4; ++k) {
    I.system.realize(st, SimTK::Stage::Acceleration);
    const SimTK::Vector& qd = st.getQDot();
    const SimTK::Vector& ud = st.getUDot();
    for (int j = 0; j < nq; ++j) I.dq[j] = (k == 0 ? 0.0 : I.dq[j]) + w[k] * qd[j];
    for (int j = 0; j < nu; ++j) I.du[j] = (k == 0 ? 0.0 : I.du[j]) + w[k] * ud[j];
    const double h = k < 3 ? c[k + 1] * dt : dt / 6.0;
    const SimTK::Vector& dqs = k < 3 ? qd : I.dq;  // next stage point, or the final combination
    const SimTK::Vector& dus = k < 3 ? ud : I.du;
    // Copy before writing: updQ() invalidates the cache that holds qd and ud.
    for (int j = 0; j < nq; ++j) I.qn[j] = I.q0[j] + h * dqs[j];
    for (int j = 0; j < nu; ++j) I.un[j] = I.u0[j] + h * dus[j];
    st.updQ() = I.qn;
    st.updU() = I.un;
  }
  SimTK::Vector& q = st.updQ();
  for (int qi : I.quat_q) {
    double n = 0;
    for (int k = 0; k < 4; ++k) n += q[qi + k] * q[qi + k];
    n = std::sqrt(n);
    for (int k = 0; k < 4; ++k) q[qi + k] /= n;
  }
  // Leave accelerations at the new state available, as FAST's MultibodySystem::Advance does; the
  // next step's first stage then finds them cached.
  I.system.realize(st, SimTK::Stage::Acceleration);
}

}  // namespace fast::simbody_mirror
