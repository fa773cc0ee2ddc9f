#pragma once
// A serial chain of revolute joints built from fixed transforms (thesis Appendix A), with the
// kinematic and inertial quantities the model needs: frame poses, point Jacobians, the link
// inertia M(q), its partial derivatives ∂M/∂q_k, the Coriolis vector c(q, q̇) and its derivatives.
//
// Frame convention (docs/parameters.md, "Reading Appendix A (frame convention)"): the pose of the
// frame after joint j is T_j = F_0 R_z(q_0) F_1 R_z(q_1) … F_j R_z(q_j), where F_i are the fixed
// transforms (eq. (A.4)–(A.7), (A.10)–(A.12)) and R_z(+q) is the inverse of eq. (A.8). The head
// (EOF) frame is T_{N−1} F_N. Joint j turns about the z axis z_j of its frame, through the frame
// origin o_j.

#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace doggy::robot {

/// A rigid part moving with the frame after joint `joint`: mass, COM and inertia about the COM
/// in that frame's coordinates.
struct ChainBody {
  int joint = 0;
  double mass_kg = 0.0;
  Eigen::Vector3d com_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_about_com_kgm2 = Eigen::Matrix3d::Zero();
};

template <int N>
class SerialChain {
 public:
  static constexpr int kJoints = N;
  static constexpr std::size_t kJointCount = static_cast<std::size_t>(N);
  using JointVector = Eigen::Matrix<double, N, 1>;
  using JointMatrix = Eigen::Matrix<double, N, N>;
  using PointJacobian = Eigen::Matrix<double, 3, N>;
  using FixedTransforms = std::array<Eigen::Isometry3d, kJointCount + 1>;

  /// The world pose of every joint frame (after its rotation) and of the head frame.
  struct Poses {
    std::array<Eigen::Matrix3d, kJointCount> rotation;  // world ← frame after joint j
    std::array<Eigen::Vector3d, kJointCount> origin_m;  // o_j, on joint axis j
    std::array<Eigen::Vector3d, kJointCount> axis;      // z_j in world coordinates (unit)
    Eigen::Isometry3d head = Eigen::Isometry3d::Identity();
  };

  /// Bodies on the same joint are merged into one equivalent rigid body (total mass, common
  /// centre of mass, inertia by the parallel-axis theorem): the kinetic energy is the same and
  /// M(q) costs one body per joint instead of one per part.
  SerialChain(const FixedTransforms& fixed, const std::vector<ChainBody>& bodies)
      : fixed_(fixed), bodies_(mergeBodiesPerJoint(bodies)) {}

  const std::vector<ChainBody>& bodies() const { return bodies_; }

  Poses poses(const JointVector& q) const {
    Poses out;
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    for (int j = 0; j < N; ++j) {
      t = t * fixed_[static_cast<std::size_t>(j)];
      const auto jj = static_cast<std::size_t>(j);
      out.origin_m[jj] = t.translation();
      out.axis[jj] = t.linear().col(2);
      // Post-multiplying by R_z(q) mixes the first two columns; cheaper than a 3×3 product.
      const double c = std::cos(q(j)), s = std::sin(q(j));
      const Eigen::Vector3d x_axis = t.linear().col(0), y_axis = t.linear().col(1);
      t.linear().col(0) = c * x_axis + s * y_axis;
      t.linear().col(1) = c * y_axis - s * x_axis;
      out.rotation[jj] = t.linear();
    }
    out.head = t * fixed_[kJointCount];
    return out;
  }

  /// Position of the head centre (origin of the EOF frame), metres.
  Eigen::Vector3d headPosition(const JointVector& q) const { return poses(q).head.translation(); }

  /// ∂p/∂q of a point fixed to the frame after joint `joint` (columns beyond it are zero).
  static PointJacobian pointJacobian(const Poses& poses, int joint, const Eigen::Vector3d& point_m) {
    PointJacobian jac = PointJacobian::Zero();
    for (int j = 0; j <= joint; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      jac.col(j) = poses.axis[jj].cross(point_m - poses.origin_m[jj]);
    }
    return jac;
  }

  /// Angular velocity Jacobian (world coordinates) of the frame after joint `joint`.
  static PointJacobian angularJacobian(const Poses& poses, int joint) {
    PointJacobian jac = PointJacobian::Zero();
    for (int j = 0; j <= joint; ++j) jac.col(j) = poses.axis[static_cast<std::size_t>(j)];
    return jac;
  }

  /// Head-centre Jacobian ∂f_kin/∂q.
  PointJacobian headJacobian(const JointVector& q) const {
    const Poses p = poses(q);
    return pointJacobian(p, N - 1, p.head.translation());
  }

  /// ∂(J(q) q̇)/∂q for the head centre: the derivative of the head velocity f_vel (eq. (5.6))
  /// with respect to the joint angles (∂f_vel/∂q̇ is the head Jacobian itself).
  PointJacobian headVelocityJacobianWrtAngles(const JointVector& q, const JointVector& qd) const {
    const Poses p = poses(q);
    const Eigen::Vector3d head = p.head.translation();
    PointJacobian out = PointJacobian::Zero();
    for (int i = 0; i < N; ++i) {
      const Eigen::Vector3d& zi = p.axis[static_cast<std::size_t>(i)];
      Eigen::Vector3d column = Eigen::Vector3d::Zero();
      for (int j = 0; j < N; ++j) {
        const Eigen::Vector3d& zj = p.axis[static_cast<std::size_t>(j)];
        const Eigen::Vector3d dj = i < j ? Eigen::Vector3d(zi.cross(zj.cross(head - p.origin_m[static_cast<std::size_t>(j)])))
                                         : Eigen::Vector3d(zj.cross(zi.cross(head - p.origin_m[static_cast<std::size_t>(i)])));
        column += dj * qd(j);
      }
      out.col(i) = column;
    }
    return out;
  }

  /// Link inertia M(q) = Σ m J_vᵀJ_v + J_ωᵀ (R I Rᵀ) J_ω over all bodies.
  JointMatrix massMatrix(const JointVector& q) const {
    const Poses p = poses(q);
    JointMatrix m = JointMatrix::Zero();
    for (const ChainBody& body : bodies_) {
      const auto& rot = p.rotation[static_cast<std::size_t>(body.joint)];
      const Eigen::Vector3d com = rot * body.com_m + p.origin_m[static_cast<std::size_t>(body.joint)];
      const PointJacobian jv = pointJacobian(p, body.joint, com);
      // J_ωᵀ (R I Rᵀ) J_ω with the axes taken into the body frame once: (RᵀJ_ω)ᵀ I (RᵀJ_ω).
      const PointJacobian jw_body = rot.transpose().lazyProduct(angularJacobian(p, body.joint));
      const PointJacobian inertia_jw = body.inertia_about_com_kgm2.lazyProduct(jw_body);
      m.noalias() += body.mass_kg * jv.transpose().lazyProduct(jv);
      m.noalias() += jw_body.transpose().lazyProduct(inertia_jw);
    }
    return m;
  }

  /// M(q) and its partial derivatives ∂M/∂q_k, k = 0..N−1, in closed form (chain rule on the
  /// Jacobians: ∂z_j/∂q_i = z_i × z_j for i < j; ∂(p − o_j)/∂q_i = z_i × (p − o_{max(i,j)})).
  void massMatrixAndDerivatives(const JointVector& q, JointMatrix& m,
                                std::array<JointMatrix, kJointCount>& dm_dq) const {
    const Poses p = poses(q);
    m.setZero();
    for (auto& d : dm_dq) d.setZero();
    for (const ChainBody& body : bodies_) {
      const int k = body.joint;
      const auto& rot = p.rotation[static_cast<std::size_t>(k)];
      const Eigen::Vector3d com = rot * body.com_m + p.origin_m[static_cast<std::size_t>(k)];
      const PointJacobian jv = pointJacobian(p, k, com);
      const PointJacobian jw = angularJacobian(p, k);
      const Eigen::Matrix3d inertia_world = rot * body.inertia_about_com_kgm2 * rot.transpose();
      m.noalias() += body.mass_kg * jv.transpose() * jv;
      m.noalias() += jw.transpose() * inertia_world * jw;
      for (int i = 0; i <= k; ++i) {
        const Eigen::Vector3d& zi = p.axis[static_cast<std::size_t>(i)];
        PointJacobian djv = PointJacobian::Zero();
        PointJacobian djw = PointJacobian::Zero();
        for (int j = 0; j <= k; ++j) {
          const Eigen::Vector3d& zj = p.axis[static_cast<std::size_t>(j)];
          if (i < j) {
            djv.col(j) = zi.cross(zj.cross(com - p.origin_m[static_cast<std::size_t>(j)]));
            djw.col(j) = zi.cross(zj);
          } else {
            djv.col(j) = zj.cross(zi.cross(com - p.origin_m[static_cast<std::size_t>(i)]));
          }
        }
        const Eigen::Matrix3d zx = skew(zi);
        const Eigen::Matrix3d dinertia = zx * inertia_world - inertia_world * zx;
        JointMatrix& d = dm_dq[static_cast<std::size_t>(i)];
        const JointMatrix jvt_djv = jv.transpose() * djv;
        const JointMatrix jwt_i_djw = jw.transpose() * inertia_world * djw;
        d.noalias() += body.mass_kg * (jvt_djv + jvt_djv.transpose());
        d.noalias() += jwt_i_djw + jwt_i_djw.transpose();
        d.noalias() += jw.transpose() * dinertia * jw;
      }
    }
  }

  /// Coriolis and centrifugal vector c(q, q̇) = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q (Christoffel form), and
  /// optionally its derivative with respect to q̇.
  static JointVector coriolis(const std::array<JointMatrix, kJointCount>& dm_dq, const JointVector& qd,
                              JointMatrix* dc_dqd = nullptr) {
    JointMatrix m_dot = JointMatrix::Zero();
    JointMatrix dm_qd;  // column k: (∂M/∂q_k) q̇
    for (int k = 0; k < N; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      m_dot += dm_dq[kk] * qd(k);
      dm_qd.col(k) = dm_dq[kk] * qd;
    }
    // ½ q̇ᵀ (∂M/∂q_i) q̇ = ½ (dm_qd.col(i))ᵀ q̇
    const JointVector c = m_dot * qd - 0.5 * dm_qd.transpose() * qd;
    if (dc_dqd != nullptr) *dc_dqd = m_dot + dm_qd - dm_qd.transpose();
    return c;
  }

  /// ∂c/∂q of the Coriolis vector c(q, q̇) of coriolis(), in closed form (the calibration needs it
  /// exact, robot/calibration/README.md). c is written as the Newton–Euler sum over the bodies,
  ///   c = Σ_b m J_vᵀ a_b + J_ωᵀ h_b,   h_b = I_b α_b + ω_b × I_b ω_b,
  /// with a_b = J̇_v q̇ and α_b = J̇_ω q̇ the body's accelerations at q̈ = 0 (I_b = R I Rᵀ in world
  /// coordinates), and differentiated factor by factor. Every derivative is a rotation of a
  /// vector attached to the chain: with r_j = com − o_j and P(j) = z_j × r_j (J_v's column j),
  /// ∂P(j)/∂q_t = z_t × P(j) for t < j and z_j × P(t) for t ≥ j; ∂z_j/∂q_t = z_t × z_j for
  /// t < j, else 0; ∂I_b/∂q_t = [z_t]× I_b − I_b [z_t]×; columns beyond the body's joint are 0.
  /// Costs O(N²) vector operations per body (the accelerations' derivatives are summed from
  /// prefix and suffix sums over the joints).
  JointMatrix coriolisAngleJacobian(const JointVector& q, const JointVector& qd) const {
    const Poses p = poses(q);
    JointMatrix jacobian = JointMatrix::Zero();
    using Vectors = std::array<Eigen::Vector3d, kJointCount + 1>;
    for (const ChainBody& body : bodies_) {
      const int k = body.joint;
      const auto& rot = p.rotation[static_cast<std::size_t>(k)];
      const Eigen::Vector3d com = rot * body.com_m + p.origin_m[static_cast<std::size_t>(k)];
      const Eigen::Matrix3d inertia = rot * body.inertia_about_com_kgm2 * rot.transpose();
      Vectors z{}, column{}, rate_before{}, weighted{};  // z_j, P(j), ω_{<j}, W_j = 2 ω_{<j} + q̇_j z_j
      rate_before[0].setZero();
      for (int j = 0; j <= k; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        z[jj] = p.axis[jj];
        column[jj] = z[jj].cross(com - p.origin_m[jj]);
        weighted[jj] = 2.0 * rate_before[jj] + qd(j) * z[jj];
        rate_before[jj + 1] = rate_before[jj] + qd(j) * z[jj];
      }
      const Eigen::Vector3d omega = rate_before[static_cast<std::size_t>(k) + 1];
      // Suffix sums from joint t on: V = Σ q̇_j P(j), A = Σ q̇_j W_j × P(j), B = Σ q̇_j ω_{<j} × z_j.
      Vectors velocity_from{}, acceleration_from{}, angular_from{};
      velocity_from[static_cast<std::size_t>(k) + 1].setZero();
      acceleration_from[static_cast<std::size_t>(k) + 1].setZero();
      angular_from[static_cast<std::size_t>(k) + 1].setZero();
      for (int j = k; j >= 0; --j) {
        const auto jj = static_cast<std::size_t>(j);
        velocity_from[jj] = velocity_from[jj + 1] + qd(j) * column[jj];
        acceleration_from[jj] = acceleration_from[jj + 1] + qd(j) * weighted[jj].cross(column[jj]);
        angular_from[jj] = angular_from[jj + 1] + qd(j) * rate_before[jj].cross(z[jj]);
      }
      const Eigen::Vector3d acceleration = acceleration_from[0];  // a_b = Σ_{s,j} q̇_s q̇_j P(min, max)
      const Eigen::Vector3d angular_acceleration = angular_from[0];
      const Eigen::Vector3d inertia_omega = inertia * omega;
      const Eigen::Vector3d bias_torque = inertia * angular_acceleration + omega.cross(inertia_omega);  // h_b
      for (int t = 0; t <= k; ++t) {
        const auto tt = static_cast<std::size_t>(t);
        const Eigen::Vector3d& zt = z[tt];
        const Eigen::Vector3d& before = rate_before[tt];                  // ω_{<t}
        const Eigen::Vector3d through = rate_before[tt + 1];               // ω_{≤t}
        const Eigen::Vector3d after = omega - through;                     // ω_{>t}
        // ∂a/∂q_t: the sorted triples (t; s ≤ j) with t first, t in the middle, t last.
        Eigen::Vector3d d_acceleration = zt.cross(acceleration_from[tt] - 2.0 * before.cross(velocity_from[tt])) +
                                         2.0 * before.cross(zt.cross(velocity_from[tt]));
        for (int j = 0; j < t; ++j) {
          const auto jj = static_cast<std::size_t>(j);
          d_acceleration += qd(j) * weighted[jj].cross(z[jj].cross(column[tt]));
        }
        const Eigen::Vector3d d_omega = zt.cross(after);
        const Eigen::Vector3d angular_after = angular_from[tt + 1] - through.cross(after);  // Σ_{t<s<j} q̇_s q̇_j z_s × z_j
        const Eigen::Vector3d d_angular_acceleration = zt.cross(angular_after) + through.cross(zt.cross(after));
        const Eigen::Matrix3d zx = skew(zt);
        const Eigen::Matrix3d d_inertia = zx * inertia - inertia * zx;
        const Eigen::Vector3d d_bias_torque = d_inertia * angular_acceleration + inertia * d_angular_acceleration +
                                              d_omega.cross(inertia_omega) +
                                              omega.cross(d_inertia * omega + inertia * d_omega);
        for (int i = 0; i <= k; ++i) {
          const auto ii = static_cast<std::size_t>(i);
          const Eigen::Vector3d d_column = t < i ? Eigen::Vector3d(zt.cross(column[ii])) : Eigen::Vector3d(z[ii].cross(column[tt]));
          double entry = body.mass_kg * (d_column.dot(acceleration) + column[ii].dot(d_acceleration)) +
                         z[ii].dot(d_bias_torque);
          if (t < i) entry += zt.cross(z[ii]).dot(bias_torque);
          jacobian(i, t) += entry;
        }
      }
    }
    return jacobian;
  }

  static std::vector<ChainBody> mergeBodiesPerJoint(const std::vector<ChainBody>& parts) {
    std::vector<ChainBody> merged;
    for (int joint = 0; joint < N; ++joint) {
      ChainBody body;
      body.joint = joint;
      Eigen::Vector3d first_moment = Eigen::Vector3d::Zero();
      for (const ChainBody& part : parts) {
        if (part.joint != joint) continue;
        body.mass_kg += part.mass_kg;
        first_moment += part.mass_kg * part.com_m;
      }
      if (!(body.mass_kg > 0.0)) continue;
      body.com_m = first_moment / body.mass_kg;
      for (const ChainBody& part : parts) {
        if (part.joint != joint) continue;
        const Eigen::Vector3d r = part.com_m - body.com_m;
        body.inertia_about_com_kgm2 += part.inertia_about_com_kgm2 +
                                       part.mass_kg * (r.squaredNorm() * Eigen::Matrix3d::Identity() - r * r.transpose());
      }
      merged.push_back(body);
    }
    return merged;
  }

  static Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
    Eigen::Matrix3d s;
    s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
    return s;
  }

 private:
  FixedTransforms fixed_;
  std::vector<ChainBody> bodies_;
};

}  // namespace doggy::robot
