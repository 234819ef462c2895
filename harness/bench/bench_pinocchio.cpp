// Times Pinocchio's RNEA and CRBA (and generalized gravity) on the model's equivalent open
// chain, on the same input states as bench_generated.c, alone and then interleaved with the
// generated counterparts (bench_subjects.h) for the ratios. Benchmark only: never linked into
// the toolchain's products. Prints "<name> <median ns per call>" lines, then one line
// "pair <ours> <pinocchio> <median ratio pinocchio/ours> <ours ns> <pinocchio ns>" per pair.
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "bench_pinocchio_chain.hpp"
#include "bench_subjects.h"
extern "C" {
#include "bench_timing.h"
}

namespace {
constexpr int kPool = 256;
constexpr int kStateLen = BENCH_STATE_LEN;  // same layout as bench_generated.c
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: bench_pinocchio PARAMS_FILE STATES_FILE\n";
    return 2;
  }
  if (bench_subjects_load(argv[2]) != 0) return 2;
  std::ifstream params(argv[1]);
  pinocchio::Model model;
  if (!bench_chain::build(params, model)) {
    std::cerr << "bench_pinocchio: cannot read " << argv[1] << "\n";
    return 2;
  }
  std::ifstream states(argv[2]);
  std::vector<Eigen::VectorXd> q(kPool), v(kPool), a(kPool);
  for (int i = 0; i < kPool; ++i) {
    double s[kStateLen];
    for (double& value : s) states >> value;
    q[i] = Eigen::Map<Eigen::VectorXd>(s, 6);
    v[i] = Eigen::Map<Eigen::VectorXd>(s + 6, 6);
    a[i] = Eigen::Map<Eigen::VectorXd>(s + 12, 6);
  }
  if (!states) {
    std::cerr << "bench_pinocchio: cannot read " << argv[2] << "\n";
    return 2;
  }
  pinocchio::Data data(model);
  volatile double sink = 0;
  const auto rnea = [&](long it) {
    const int s = static_cast<int>(it & (kPool - 1));
    return pinocchio::rnea(model, data, q[s], v[s], a[s])[0];
  };
  const auto crba = [&](long it) { return pinocchio::crba(model, data, q[it & (kPool - 1)])(0, 0); };
  const auto gravity = [&](long it) {
    return pinocchio::computeGeneralizedGravity(model, data, q[it & (kPool - 1)])[0];
  };
  double ns;
  BENCH_MEASURE(ns, sink = sink + rnea(it));
  std::printf("pinocchio_rnea %.3f\n", ns);
  BENCH_MEASURE(ns, sink = sink + crba(it));
  std::printf("pinocchio_crba %.3f\n", ns);
  BENCH_MEASURE(ns, sink = sink + gravity(it));
  std::printf("pinocchio_gravity %.3f\n", ns);

  bench_pair pair;
  BENCH_PAIRED(pair, sink = sink + bench_inverse_dynamics(it), sink = sink + rnea(it));
  BENCH_PRINT_PAIR("inverse_dynamics", "pinocchio_rnea", pair);
  BENCH_PAIRED(pair, sink = sink + bench_mass_matrix(it), sink = sink + crba(it));
  BENCH_PRINT_PAIR("mass_matrix", "pinocchio_crba", pair);
  BENCH_PAIRED(pair, sink = sink + bench_gravity(it), sink = sink + gravity(it));
  BENCH_PRINT_PAIR("gravity", "pinocchio_gravity", pair);
  BENCH_PAIRED(pair, sink = sink + bench_control_cycle(it), sink = sink + rnea(it));
  BENCH_PRINT_PAIR("control_cycle", "pinocchio_rnea", pair);
  if (bench_failures() != 0) {
    std::cerr << "bench_pinocchio: " << bench_failures() << " harness calls failed\n";
    return 1;
  }
  return 0;
}
