// The strongest peer of the generated dynamics: Pinocchio's own RNEA and CRBA evaluated on
// casadi::SX over the model's equivalent open chain (the double model of
// bench_pinocchio_chain.hpp, cast), with common subexpressions merged and exported by CasADi's
// code generator with the options codegen/emit.py uses, so the two differ only in the
// algorithm. Writes DIR/pincg_rnea.c (q, v, a -> tau) and DIR/pincg_crba.c (q -> M, full and
// symmetric: Pinocchio computes the upper triangle). For the CRBA both of Pinocchio's
// conventions are tried and the one with fewer operations kept. Prints
// "<name> <instructions>" lines. Benchmark only: never part of the toolchain's products.
#include <pinocchio/autodiff/casadi.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>

#include <casadi/casadi.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include "bench_pinocchio_chain.hpp"

namespace {
using ADScalar = casadi::SX;
using ADModel = pinocchio::ModelTpl<ADScalar>;
using ADData = pinocchio::DataTpl<ADScalar>;
using ADVector = ADModel::VectorXs;
using ADMatrix = ADData::MatrixXs;

ADVector symbols(const casadi::SX& s) {
  ADVector v(s.size1());
  for (casadi_int k = 0; k < s.size1(); ++k) v[k] = s(k);
  return v;
}

casadi::SX to_sx(const ADMatrix& m) {
  casadi::SX out = casadi::SX::zeros(m.rows(), m.cols());
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i) out(i, j) = m(i, j);
  return out;
}

casadi::Function finish(const std::string& name, const std::vector<casadi::SX>& in, const casadi::SX& out,
                        const std::vector<std::string>& in_names, const std::string& out_name) {
  // As codegen.table.build_function: common subexpressions merged, outputs dense.
  return casadi::Function(name, in, {casadi::SX::densify(casadi::SX::cse(std::vector<casadi::SX>{out})[0])}, in_names, {out_name});
}

void write(const casadi::Function& f, const std::string& dir, const std::string& integer) {
  // As codegen.emit._function_body.
  casadi::CodeGenerator cg(f.name(), {{"with_header", false}, {"casadi_real", "double"}, {"casadi_int", integer}});
  cg.add(f);
  std::ofstream(dir + "/" + f.name() + ".c") << cg.dump();
  std::printf("%s %lld\n", f.name().c_str(), static_cast<long long>(f.n_instructions()));
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: pincg_generate PARAMS_FILE OUT_DIR CASADI_INT\n";
    return 2;
  }
  std::ifstream params(argv[1]);
  pinocchio::Model model;
  if (!bench_chain::build(params, model)) {
    std::cerr << "pincg_generate: cannot read " << argv[1] << "\n";
    return 2;
  }
  const ADModel ad_model = model.cast<ADScalar>();
  const casadi::SX q = casadi::SX::sym("q", model.nq), v = casadi::SX::sym("v", model.nv),
                   a = casadi::SX::sym("a", model.nv);

  ADData data(ad_model);
  pinocchio::rnea(ad_model, data, symbols(q), symbols(v), symbols(a));
  write(finish("pincg_rnea", {q, v, a}, to_sx(data.tau), {"q", "v", "a"}, "tau"), argv[2], argv[3]);

  casadi::Function best;
  for (const pinocchio::Convention convention : {pinocchio::Convention::LOCAL, pinocchio::Convention::WORLD}) {
    ADData d(ad_model);
    pinocchio::crba(ad_model, d, symbols(q), convention);
    ADMatrix m = d.M;
    m.triangularView<Eigen::StrictlyLower>() = m.transpose().triangularView<Eigen::StrictlyLower>();
    const casadi::Function f = finish("pincg_crba", {q}, to_sx(m), {"q"}, "M");
    if (best.is_null() || f.n_instructions() < best.n_instructions()) best = f;
  }
  write(best, argv[2], argv[3]);
  return 0;
}
