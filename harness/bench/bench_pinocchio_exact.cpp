// The exact model's closed chain (spec section 3b) in Pinocchio, timed: pinocchio::constraintDynamics
// (KKT of the full tree with the three spherical-joint loop closures as CONTACT_3D constraints),
// alone and interleaved with the generated exact forward dynamics (bench_subjects.h). Benchmark
// only: never linked into the toolchain's products.
//
// Usage: bench_pinocchio_exact PARAMS_FILE STATES_FILE [--dump]
//
// PARAMS_FILE (written by tricept/bench_exact.py, pinocchio_exact_params): whitespace-separated
// numbers after a format tag; the line breaks are only for reading.
//   tricept-exact-params-1
//   gx gy gz                                  gravity, base frame
//   d_w                                       wrist offset
//   6 lines, gimbal sleeve platform wrist1 wrist2 wrist3:
//     mass comx comy comz Ixx Iyy Izz Ixy Ixz Iyz      (body frame, inertia about the com)
//   3 lines, legs 1..3:
//     ax ay az bx by bz cx cy cz              a_i (base), b_i (platform), Cardan axis c_i (unit)
//   cylinder_mass cylinder_com Ixx Iyy Izz Ixy Ixz Iyz    (com along u_i from a_i, leg frame)
//   piston_mass piston_com Ixx Iyy Izz Ixy Ixz Iyz        (com along u_i from s_i, leg frame)
// STATES_FILE: 256 lines of 125 numbers (bench_subjects.h layout): x at 0..5, xdot at 6..11,
// gamma at 43..48.
//
// The tree (same as tests/pinocchio_exact_reference.py): the arm R_x R_y P_z [d_w along z] R_z R_y
// R_z with its six bodies; per leg, from the universe: at a_i with rotation R0 = [c_i n1 n2], RX
// (Cardan angle about c_i); a constant Rz(pi) then RY (the Cardan's second axis); then PZ (the
// leg length). For cos(theta2) > 0 the RY and PZ bodies' frames are the spec's leg frame
// [x_l y_l z_l] (z_l = u_i, y_l = c_i x u_i / |c_i x u_i|), so the leg inertias go in unrotated.
// Loop closures: the PZ joint's origin (s_i) coincides with the platform point b_i, CONTACT_3D.
// v = [xdot, (theta1', theta2', q_i') per leg]; tau = [gamma, 0 ... 0]: the legs are passive.
//
// Prints "pinocchio_constrained_fd <median ns per call>", then
// "pair exact_forward_dynamics pinocchio_constrained_fd <ratio pinocchio/ours> <ours ns> <pinocchio ns>".
// With --dump, only one line per pool state: "cfd" and the 6 arm accelerations (%.17g).
// Compiled with -DBENCH_NO_OURS it neither needs nor times the generated code (no pair line);
// otherwise bench_exact_forward_dynamics is a weak reference, so the program also links before
// the subjects provide it, and then skips the pair with a note on stderr.
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"  // Pinocchio marks this API "unsupported"
#endif
#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#ifndef BENCH_NO_OURS
#include "bench_subjects.h"
extern "C" double bench_exact_forward_dynamics(long it) __attribute__((weak));
#endif
extern "C" {
#include "bench_timing.h"
}

namespace {
constexpr int kPool = 256;
constexpr int kStateLen = 125;  // BENCH_STATE_LEN of bench_subjects.h
constexpr int kX = 0, kXdot = 6, kGamma = 43;
constexpr int kArm = 6, kNv = 15;
// States with a leg axis within this of its Cardan singular set u = +-c are refused.
const double kMinSinCardan = std::sin(5.0 * 3.14159265358979323846 / 180.0);
constexpr double kConsistencyTol = 1e-9;  // loop residuals of the prepared states, m and m/s

using Eigen::Matrix3d;
using Eigen::Vector3d;

struct ExactChain {
  pinocchio::Model model;
  pinocchio::JointIndex platform = 0;
  pinocchio::JointIndex piston[3] = {0, 0, 0};
  Vector3d a[3], b[3], c[3];
  Matrix3d r0[3];
};

Matrix3d inertia_matrix(const double i[6]) {
  Matrix3d m;
  m << i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2];
  return m;
}

Matrix3d rot_x(double t) {
  Matrix3d r;
  r << 1, 0, 0, 0, std::cos(t), -std::sin(t), 0, std::sin(t), std::cos(t);
  return r;
}

Matrix3d rot_y(double t) {
  Matrix3d r;
  r << std::cos(t), 0, std::sin(t), 0, 1, 0, -std::sin(t), 0, std::cos(t);
  return r;
}

// A right-handed rotation whose first column is the unit vector c.
Matrix3d leg_basis(const Vector3d& c) {
  int k = 0;
  for (int j = 1; j < 3; ++j)
    if (std::fabs(c[j]) < std::fabs(c[k])) k = j;
  const Vector3d n1 = c.cross(Vector3d::Unit(k)).normalized();
  Matrix3d r;
  r.col(0) = c;
  r.col(1) = n1;
  r.col(2) = c.cross(n1);
  return r;
}

bool build(std::istream& in, ExactChain& ch) {
  std::string tag;
  in >> tag;
  if (tag != "tricept-exact-params-1") return false;
  double g[3], d_w;
  in >> g[0] >> g[1] >> g[2] >> d_w;
  pinocchio::Model& model = ch.model;
  model = pinocchio::Model();
  model.gravity = pinocchio::Motion(Vector3d(g[0], g[1], g[2]), Vector3d::Zero());
  pinocchio::JointIndex parent = 0;
  for (int k = 0; k < 6; ++k) {
    double m, com[3], i[6];
    in >> m >> com[0] >> com[1] >> com[2] >> i[0] >> i[1] >> i[2] >> i[3] >> i[4] >> i[5];
    const pinocchio::SE3 placement(Matrix3d::Identity(), k == 3 ? Vector3d(0, 0, d_w) : Vector3d::Zero());
    const std::string name = "arm" + std::to_string(k);
    switch (k) {
      case 0: parent = model.addJoint(parent, pinocchio::JointModelRX(), placement, name); break;
      case 1: parent = model.addJoint(parent, pinocchio::JointModelRY(), placement, name); break;
      case 2: parent = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name); break;
      case 3: parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name); break;
      case 4: parent = model.addJoint(parent, pinocchio::JointModelRY(), placement, name); break;
      default: parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name); break;
    }
    model.appendBodyToJoint(parent, pinocchio::Inertia(m, Vector3d(com[0], com[1], com[2]), inertia_matrix(i)),
                            pinocchio::SE3::Identity());
    if (k == 2) ch.platform = parent;
  }
  for (int l = 0; l < 3; ++l)
    for (Vector3d* v : {&ch.a[l], &ch.b[l], &ch.c[l]}) in >> (*v)[0] >> (*v)[1] >> (*v)[2];
  double cyl_m, cyl_com, cyl_i[6], pis_m, pis_com, pis_i[6];
  in >> cyl_m >> cyl_com;
  for (double& v : cyl_i) in >> v;
  in >> pis_m >> pis_com;
  for (double& v : pis_i) in >> v;
  if (!in) return false;
  Matrix3d rz_pi = Matrix3d::Identity();
  rz_pi(0, 0) = rz_pi(1, 1) = -1.0;
  for (int l = 0; l < 3; ++l) {
    if (std::fabs(ch.c[l].norm() - 1.0) > 1e-9) return false;
    ch.r0[l] = leg_basis(ch.c[l]);
    const std::string name = "leg" + std::to_string(l + 1);
    const auto j1 = model.addJoint(0, pinocchio::JointModelRX(), pinocchio::SE3(ch.r0[l], ch.a[l]), name + "_cardan1");
    const auto j2 = model.addJoint(j1, pinocchio::JointModelRY(), pinocchio::SE3(rz_pi, Vector3d::Zero()),
                                   name + "_cardan2");
    model.appendBodyToJoint(j2, pinocchio::Inertia(cyl_m, Vector3d(0, 0, cyl_com), inertia_matrix(cyl_i)),
                            pinocchio::SE3::Identity());
    const auto j3 = model.addJoint(j2, pinocchio::JointModelPZ(), pinocchio::SE3::Identity(), name + "_piston");
    model.appendBodyToJoint(j3, pinocchio::Inertia(pis_m, Vector3d(0, 0, pis_com), inertia_matrix(pis_i)),
                            pinocchio::SE3::Identity());
    ch.piston[l] = j3;
  }
  return model.nv == kNv && model.nq == kNv;
}

// q and v of the full tree from x and xdot: the leg joints from the platform points s_i and
// their velocities (spec section 2), on the branch cos(theta2) > 0. False near a Cardan singularity.
bool full_state(const ExactChain& ch, const double* x, const double* xd, Eigen::VectorXd& q, Eigen::VectorXd& v) {
  q.setZero(kNv);
  v.setZero(kNv);
  for (int k = 0; k < kArm; ++k) {
    q[k] = x[k];
    v[k] = xd[k];
  }
  const Matrix3d rx = rot_x(x[0]);
  const Matrix3d rp = rx * rot_y(x[1]);
  const Vector3d ez = Vector3d::UnitZ();
  const Vector3d p = rp * (x[2] * ez);
  const Vector3d omega = xd[0] * Vector3d::UnitX() + xd[1] * (rx * Vector3d::UnitY());
  const Vector3d pdot = omega.cross(p) + xd[2] * (rp * ez);
  for (int l = 0; l < 3; ++l) {
    const Vector3d rb = rp * ch.b[l];
    const Vector3d s = p + rb;
    const Vector3d sdot = pdot + omega.cross(rb);
    const Vector3d d = s - ch.a[l];
    const double len = d.norm();
    const Vector3d u = d / len;
    const Vector3d cu = ch.c[l].cross(u);
    const double sin_cu = cu.norm();
    if (!(sin_cu > kMinSinCardan)) return false;
    const Vector3d y_l = cu / sin_cu;
    const Vector3d x_l = y_l.cross(u);
    const Matrix3d& r0 = ch.r0[l];
    // The RY joint's frame R0 Rx(theta1) Rz(pi) has columns (-c, y_l, g3), g3 = -c x y_l.
    const Vector3d g3 = (-ch.c[l]).cross(y_l);
    q[kArm + 3 * l] = std::atan2(-r0.col(2).dot(y_l), -r0.col(1).dot(y_l));
    q[kArm + 3 * l + 1] = std::atan2(-ch.c[l].dot(u), g3.dot(u));
    q[kArm + 3 * l + 2] = len;
    // sdot = len (theta1' c x u + theta2' y_l x u) + len' u = len |c x u| theta1' y_l + len theta2' x_l + len' u.
    v[kArm + 3 * l] = y_l.dot(sdot) / (len * sin_cu);
    v[kArm + 3 * l + 1] = x_l.dot(sdot) / len;
    v[kArm + 3 * l + 2] = u.dot(sdot);
  }
  return true;
}

// Largest loop residual (position and velocity) of a prepared state, computed by Pinocchio.
double loop_residual(const ExactChain& ch, pinocchio::Data& data, const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
  pinocchio::forwardKinematics(ch.model, data, q, v);
  double worst = 0;
  for (int l = 0; l < 3; ++l) {
    const Vector3d s_piston = data.oMi[ch.piston[l]].translation();
    const Vector3d s_platform = data.oMi[ch.platform].act(ch.b[l]);
    const pinocchio::Motion vp = data.oMi[ch.piston[l]].act(data.v[ch.piston[l]]);  // world frame, at O
    const pinocchio::Motion vb = data.oMi[ch.platform].act(data.v[ch.platform]);
    const Vector3d dv = (vp.linear() + vp.angular().cross(s_piston)) - (vb.linear() + vb.angular().cross(s_platform));
    worst = std::max(worst, std::max((s_piston - s_platform).lpNorm<Eigen::Infinity>(), dv.lpNorm<Eigen::Infinity>()));
  }
  return worst;
}
}  // namespace

int main(int argc, char** argv) {
  const bool dump = argc == 4 && std::strcmp(argv[3], "--dump") == 0;
  if (argc != 3 && !dump) {
    std::cerr << "usage: bench_pinocchio_exact PARAMS_FILE STATES_FILE [--dump]\n";
    return 2;
  }
#ifndef BENCH_NO_OURS
  if (!dump && bench_subjects_load(argv[2]) != 0) return 2;
#endif
  std::ifstream params(argv[1]);
  ExactChain ch;
  if (!build(params, ch)) {
    std::cerr << "bench_pinocchio_exact: cannot read " << argv[1] << " (format tag, numbers, unit c_i)\n";
    return 2;
  }
  std::ifstream states(argv[2]);
  std::vector<Eigen::VectorXd> q(kPool), v(kPool), tau(kPool);
  pinocchio::Data data(ch.model);
  for (int i = 0; i < kPool; ++i) {
    double s[kStateLen];
    for (double& value : s) states >> value;
    if (!states) {
      std::cerr << "bench_pinocchio_exact: cannot read " << argv[2] << " (state " << i << ")\n";
      return 2;
    }
    if (!full_state(ch, s + kX, s + kXdot, q[i], v[i])) {
      std::cerr << "bench_pinocchio_exact: state " << i << " is within 5 degrees of a Cardan singularity\n";
      return 2;
    }
    const double residual = loop_residual(ch, data, q[i], v[i]);
    if (!(residual < kConsistencyTol)) {
      std::cerr << "bench_pinocchio_exact: state " << i << " does not close the loops (" << residual << ")\n";
      return 1;
    }
    tau[i] = Eigen::VectorXd::Zero(kNv);
    for (int k = 0; k < kArm; ++k) tau[i][k] = s[kGamma + k];
  }

  pinocchio::RigidConstraintModelVector cmodels;
  for (int l = 0; l < 3; ++l)
    cmodels.emplace_back(pinocchio::CONTACT_3D, ch.model, ch.piston[l], pinocchio::SE3::Identity(), ch.platform,
                         pinocchio::SE3(Matrix3d::Identity(), ch.b[l]), pinocchio::LOCAL);
  pinocchio::RigidConstraintDataVector cdatas;
  for (const auto& cm : cmodels) cdatas.emplace_back(cm);
  pinocchio::initConstraintDynamics(ch.model, data, cmodels, cdatas);
  // mu = 0 and one iteration: a single exact Cholesky solve of the KKT system (no proximal bias);
  // the Baumgarte gains of the constraint models are zero by default (no position/velocity bias).
  pinocchio::ProximalSettings settings(1e-12, 0.0, 1);

  if (dump) {
    for (int i = 0; i < kPool; ++i) {
      const Eigen::VectorXd& a = pinocchio::constraintDynamics(ch.model, data, q[i], v[i], tau[i], cmodels, cdatas,
                                                               settings);
      std::printf("cfd");
      for (int k = 0; k < kArm; ++k) std::printf(" %.17g", a[k]);
      std::printf("\n");
    }
    return 0;
  }

  volatile double sink = 0;
  const auto cfd = [&](long it) {
    const int s = static_cast<int>(it & (kPool - 1));
    return pinocchio::constraintDynamics(ch.model, data, q[s], v[s], tau[s], cmodels, cdatas, settings)[0];
  };
  double ns;
  BENCH_MEASURE(ns, sink = sink + cfd(it));
  std::printf("pinocchio_constrained_fd %.3f\n", ns);
#ifndef BENCH_NO_OURS
  if (bench_exact_forward_dynamics != nullptr) {
    bench_pair pair;
    BENCH_PAIRED(pair, sink = sink + bench_exact_forward_dynamics(it), sink = sink + cfd(it));
    BENCH_PRINT_PAIR("exact_forward_dynamics", "pinocchio_constrained_fd", pair);
  } else {
    std::cerr << "bench_pinocchio_exact: bench_exact_forward_dynamics is not linked in: no pair\n";
  }
  if (bench_failures() != 0) {
    std::cerr << "bench_pinocchio_exact: " << bench_failures() << " harness calls failed\n";
    return 1;
  }
#endif
  return 0;
}
