// The equivalent open chain of a model as a Pinocchio model, read from the parameter file that
// `tricept bench` writes (tricept/bench.py, _pinocchio_params): gravity and d_w, then one line
// "mass com(3) inertia(xx yy zz xy xz yz)" per body in chain order, the three pistons after the
// platform. Shared by bench_pinocchio.cpp (Pinocchio's C++ algorithms) and pincg_generate.cpp
// (the same algorithms on casadi::SX, exported as C). Benchmark only.
#ifndef BENCH_PINOCCHIO_CHAIN_HPP
#define BENCH_PINOCCHIO_CHAIN_HPP

#include <pinocchio/multibody.hpp>

#include <istream>
#include <string>

namespace bench_chain {

inline pinocchio::Inertia read_inertia(std::istream& in) {
  double m, c[3], i[6];
  in >> m >> c[0] >> c[1] >> c[2] >> i[0] >> i[1] >> i[2] >> i[3] >> i[4] >> i[5];
  Eigen::Matrix3d inertia;
  inertia << i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2];
  return pinocchio::Inertia(m, Eigen::Vector3d(c[0], c[1], c[2]), inertia);
}

// R_x - R_y - P_z - [d_w along z] R_z - R_y - R_z; false if the stream ran out.
inline bool build(std::istream& params, pinocchio::Model& model) {
  double g[3], d_w;
  params >> g[0] >> g[1] >> g[2] >> d_w;
  model = pinocchio::Model();
  model.gravity = pinocchio::Motion(Eigen::Vector3d(g[0], g[1], g[2]), Eigen::Vector3d::Zero());
  const Eigen::Vector3d offsets[6] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                      Eigen::Vector3d(0, 0, d_w), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  pinocchio::JointIndex parent = 0;
  for (int k = 0; k < 6; ++k) {
    const pinocchio::SE3 placement(Eigen::Matrix3d::Identity(), offsets[k]);
    const std::string name = "j" + std::to_string(k);
    switch (k) {
      case 0: parent = model.addJoint(parent, pinocchio::JointModelRX(), placement, name); break;
      case 1: parent = model.addJoint(parent, pinocchio::JointModelRY(), placement, name); break;
      case 2: parent = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name); break;
      case 3: parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name); break;
      case 4: parent = model.addJoint(parent, pinocchio::JointModelRY(), placement, name); break;
      default: parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name); break;
    }
    model.appendBodyToJoint(parent, read_inertia(params), pinocchio::SE3::Identity());
    if (k == 2)
      for (int p = 0; p < 3; ++p) model.appendBodyToJoint(parent, read_inertia(params), pinocchio::SE3::Identity());
  }
  return static_cast<bool>(params);
}

}  // namespace bench_chain

#endif
