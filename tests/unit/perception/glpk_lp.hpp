#pragma once
// The primal LP (1) of seed 000 solved by GLPK's simplex: an independent reference for DISTFIND.
#include <glpk.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <span>
#include <stdexcept>
#include <vector>

namespace forklift::perception::testing {

struct PrimalOptimum {
  double objective;  // max rho - (1/nu) sum xi_i: by strong duality equal to sum(lambda_i d_i)
  double rho;        // the maximising rho itself
};

// maximize rho - (1/nu) sum xi_i  s.t.  rho - xi_i <= d_i,  xi_i >= 0,  rho free.
// GLPK's tolerances are absolute (about 1e-7), so the LP goes to GLPK with d scaled to
// max |d_i| = 1; LP (1) is equivariant under scaling d, and the optimum is scaled back.
inline PrimalOptimum glpk_primal(std::span<const double> d, double nu, bool exact = true) {
  const int n = static_cast<int>(d.size());
  double scale = 0.0;
  for (double v : d) scale = std::max(scale, std::abs(v));
  if (scale == 0.0) scale = 1.0;
  std::unique_ptr<glp_prob, decltype(&glp_delete_prob)> lp(glp_create_prob(), &glp_delete_prob);
  glp_set_obj_dir(lp.get(), GLP_MAX);
  glp_add_cols(lp.get(), n + 1);
  glp_set_col_bnds(lp.get(), 1, GLP_FR, 0.0, 0.0);
  glp_set_obj_coef(lp.get(), 1, 1.0);
  for (int i = 0; i < n; ++i) {
    glp_set_col_bnds(lp.get(), i + 2, GLP_LO, 0.0, 0.0);
    glp_set_obj_coef(lp.get(), i + 2, -1.0 / nu);
  }
  glp_add_rows(lp.get(), n);
  std::vector<int> ia(1), ja(1);
  std::vector<double> ar(1);
  for (int i = 0; i < n; ++i) {
    glp_set_row_bnds(lp.get(), i + 1, GLP_UP, 0.0, d[static_cast<std::size_t>(i)] / scale);
    ia.push_back(i + 1), ja.push_back(1), ar.push_back(1.0);
    ia.push_back(i + 1), ja.push_back(i + 2), ar.push_back(-1.0);
  }
  glp_load_matrix(lp.get(), 2 * n, ia.data(), ja.data(), ar.data());
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  if (glp_simplex(lp.get(), &parm) != 0 || glp_get_status(lp.get()) != GLP_OPT) {
    throw std::runtime_error("GLPK did not reach an optimum");
  }
  // Polish the simplex basis in exact rational arithmetic: the reference is then the exact optimum
  // of the (scaled) double data.
  if (exact && (glp_exact(lp.get(), &parm) != 0 || glp_get_status(lp.get()) != GLP_OPT)) {
    throw std::runtime_error("GLPK's exact simplex did not reach an optimum");
  }
  return {glp_get_obj_val(lp.get()) * scale, glp_get_col_prim(lp.get(), 1) * scale};
}

}  // namespace forklift::perception::testing
