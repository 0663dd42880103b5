#include "dsf/algorithms/corner_weights.h"

#include <glpk.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "dsf/core/check.h"
#include "dsf/core/weights.h"

// cddlib in exact rational arithmetic (libcddgmp): a double converts to a
// rational exactly, so degenerate inputs (duplicates, several vectors meeting
// at one point) give the exact vertex set instead of a tolerance guess.
#define GMPRATIONAL
// setoper.h first: cdd.h uses its set type (the comment below keeps the two
// from being sorted)
#include <cddlib/setoper.h>
// then the cddlib API
#include <cddlib/cdd.h>

namespace dsf {
namespace {

// cddlib's global constants, set once per process and freed at exit; its
// statistics counters are globals too, so calls are serialized.
class CddGlobals {
 public:
  CddGlobals() { dd_set_global_constants(); }
  ~CddGlobals() { dd_free_global_constants(); }
  CddGlobals(const CddGlobals&) = delete;
  CddGlobals& operator=(const CddGlobals&) = delete;
};

std::unique_lock<std::mutex> LockCdd() {
  static CddGlobals globals;
  static std::mutex mu;
  return std::unique_lock<std::mutex>(mu);
}

struct CddMatrixDeleter {
  void operator()(dd_MatrixType* m) const { dd_FreeMatrix(m); }
};
struct CddPolyDeleter {
  void operator()(dd_PolyhedraType* p) const { dd_FreePolyhedra(p); }
};
using CddMatrix = std::unique_ptr<dd_MatrixType, CddMatrixDeleter>;
using CddPoly = std::unique_ptr<dd_PolyhedraType, CddPolyDeleter>;

// dd_ErrorType's enumerators in declaration order (cddtypes.h).
const char* CddErrorName(dd_ErrorType err) {
  static constexpr const char* kNames[] = {"DimensionTooLarge",
                                           "ImproperInputFormat",
                                           "NegativeMatrixSize",
                                           "EmptyVrepresentation",
                                           "EmptyHrepresentation",
                                           "EmptyRepresentation",
                                           "IFileNotFound",
                                           "OFileNotOpen",
                                           "NoLPObjective",
                                           "NoRealNumberSupport",
                                           "NotAvailForH",
                                           "NotAvailForV",
                                           "CannotHandleLinearity",
                                           "RowIndexOutOfRange",
                                           "ColIndexOutOfRange",
                                           "LPCycling",
                                           "NumericallyInconsistent",
                                           "NoError"};
  static_assert(std::size(kNames) == dd_NoError + 1);
  const int index = static_cast<int>(err);
  return index >= 0 && index <= dd_NoError ? kNames[index] : "unknown error";
}

Status CheckVectors(std::span<const std::vector<double>> values, int d,
                    const char* what) {
  for (size_t j = 0; j < values.size(); ++j) {
    if (static_cast<int>(values[j].size()) != d) {
      return Status::InvalidArgument(
          std::string(what) + " " + std::to_string(j) + " has " +
          std::to_string(values[j].size()) + " entries, expected " +
          std::to_string(d) + " (one per reward feature)");
    }
    for (double x : values[j]) {
      if (!std::isfinite(x)) {
        return Status::InvalidArgument(std::string(what) + " " +
                                       std::to_string(j) +
                                       " has a non-finite entry");
      }
    }
  }
  return Status::Ok();
}

// Clamps rounding negatives to 0 and rescales onto the simplex.
void ProjectOntoSimplex(std::vector<double>& w) {
  double total = 0.0;
  for (double& x : w) {
    x = std::max(x, 0.0);
    total += x;
  }
  if (total > 0.0) {
    for (double& x : w) x /= total;
  }
}

struct GlpDeleter {
  void operator()(glp_prob* p) const { glp_delete_prob(p); }
};
using GlpProblem = std::unique_ptr<glp_prob, GlpDeleter>;

GlpProblem NewSilentProblem() {
  glp_term_out(GLP_OFF);
  return GlpProblem(glp_create_prob());
}

const char* GlpStatusName(int status) {
  switch (status) {
    case GLP_OPT:
      return "optimal";
    case GLP_FEAS:
      return "feasible but not proven optimal";
    case GLP_INFEAS:
      return "infeasible (intermediate)";
    case GLP_NOFEAS:
      return "infeasible";
    case GLP_UNBND:
      return "unbounded";
    case GLP_UNDEF:
      return "undefined";
  }
  return "unknown status";
}

// Sparse constraint matrix in GLPK's 1-based triplet form.
struct Triplets {
  std::vector<int> rows = {0};
  std::vector<int> cols = {0};
  std::vector<double> vals = {0.0};
  void Add(int row, int col, double val) {
    if (val == 0.0) return;
    rows.push_back(row);
    cols.push_back(col);
    vals.push_back(val);
  }
  void LoadInto(glp_prob* lp) {
    glp_load_matrix(lp, static_cast<int>(rows.size()) - 1, rows.data(),
                    cols.data(), vals.data());
  }
};

// Primal simplex without presolve, so the final status (optimal, infeasible,
// unbounded) is always reported; anything but optimal is an error.
Status SolveLp(glp_prob* lp, const char* what) {
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  parm.presolve = GLP_OFF;
  glp_term_out(GLP_OFF);
  const int ret = glp_simplex(lp, &parm);
  if (ret != 0) {
    return Status::Internal(std::string(what) +
                            ": GLPK glp_simplex failed with code " +
                            std::to_string(ret));
  }
  const int status = glp_get_status(lp);
  if (status != GLP_OPT) {
    return Status::Internal(std::string(what) + ": GLPK reports the LP " +
                            GlpStatusName(status));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<std::vector<std::vector<double>>> CornerWeights(
    std::span<const std::vector<double>> values, int d) {
  if (d < 2) {
    return Status::InvalidArgument("corner weights need d >= 2 features, got " +
                                   std::to_string(d));
  }
  DSF_RETURN_IF_ERROR(CheckVectors(values, d, "value vector"));
  // no vectors: c is free, P has no vertices; the corners are the simplex's
  if (values.empty()) return SimplexCorners(d);

  const int n = static_cast<int>(values.size());
  std::vector<std::vector<double>> vertices;
  {
    auto lock = LockCdd();
    // H-representation of P in x = (w_1..w_d, c), rows [b, −A] for b − Ax ≥ 0
    // (Definition 4): 1 − Σw = 0 as linearity, w_i ≥ 0, c − v_jᵀw ≥ 0
    CddMatrix h(dd_CreateMatrix(1 + d + n, d + 2));
    h->representation = dd_Inequality;
    h->numbtype = dd_Rational;
    dd_set_si(h->matrix[0][0], 1);
    for (int i = 0; i < d; ++i) dd_set_si(h->matrix[0][1 + i], -1);
    set_addelem(h->linset, 1);
    for (int i = 0; i < d; ++i) dd_set_si(h->matrix[1 + i][1 + i], 1);
    for (int j = 0; j < n; ++j) {
      dd_Arow row = h->matrix[1 + d + j];
      for (int i = 0; i < d; ++i) dd_set_d(row[1 + i], -values[j][i]);
      dd_set_si(row[d + 1], 1);
    }

    // double description, rows in index order: the simplex first, then one
    // vector at a time (30 random vectors in d = 6: 0.06 s, against 1.1 s in
    // cddlib's default lexicographic order); the output's points are P's
    // vertices
    dd_ErrorType err = dd_NoError;
    CddPoly poly(dd_DDMatrix2Poly2(h.get(), dd_MinIndex, &err));
    if (err != dd_NoError || poly == nullptr) {
      return Status::Internal(
          std::string("cddlib vertex enumeration failed: ") +
          CddErrorName(err));
    }
    CddMatrix gen(dd_CopyGenerators(poly.get()));
    if (gen == nullptr) {
      return Status::Internal("cddlib returned no generators");
    }
    // points have a nonzero first column; rays (c → +∞) and lines are skipped
    for (dd_rowrange r = 0; r < gen->rowsize; ++r) {
      if (set_member(r + 1, gen->linset)) continue;
      if (dd_sgn(gen->matrix[r][0]) == 0) continue;
      const double scale = dd_get_d(gen->matrix[r][0]);
      std::vector<double> w(d);
      for (int i = 0; i < d; ++i)
        w[i] = dd_get_d(gen->matrix[r][1 + i]) / scale;
      vertices.push_back(std::move(w));
    }
  }

  // onto the simplex, lexicographic order, one weight per kCornerTolerance
  for (auto& w : vertices) ProjectOntoSimplex(w);
  std::sort(vertices.begin(), vertices.end());
  std::vector<std::vector<double>> corners;
  for (auto& w : vertices) {
    const bool seen = std::any_of(
        corners.begin(), corners.end(), [&](const std::vector<double>& c) {
          for (int i = 0; i < d; ++i) {
            if (std::abs(c[i] - w[i]) > kCornerTolerance) return false;
          }
          return true;
        });
    if (!seen) corners.push_back(std::move(w));
  }
  return corners;
}

double SmpValue(std::span<const std::vector<double>> values,
                std::span<const double> w) {
  DSF_CHECK_MSG(!values.empty(), "SmpValue needs at least one value vector");
  double best = -std::numeric_limits<double>::infinity();
  for (const auto& v : values) {
    DSF_CHECK_EQ(v.size(), w.size());
    best = std::max(best, Dot(v, w));
  }
  return best;
}

StatusOr<double> OptimisticValue(std::span<const double> w,
                                 std::span<const std::vector<double>> weights,
                                 std::span<const double> values,
                                 std::span<const double> lo,
                                 std::span<const double> hi) {
  const int d = static_cast<int>(w.size());
  if (lo.size() != w.size() || hi.size() != w.size()) {
    return Status::InvalidArgument(
        "optimistic value: w has " + std::to_string(d) +
        " entries but the box has " + std::to_string(lo.size()) + " and " +
        std::to_string(hi.size()) + "; give one bound per feature");
  }
  if (weights.size() != values.size()) {
    return Status::InvalidArgument(
        "optimistic value: " + std::to_string(weights.size()) +
        " visited weights but " + std::to_string(values.size()) +
        " values; give one value per weight");
  }
  DSF_RETURN_IF_ERROR(CheckVectors(weights, d, "visited weight"));
  for (int i = 0; i < d; ++i) {
    if (!std::isfinite(w[i]) || std::isnan(lo[i]) || std::isnan(hi[i]) ||
        lo[i] > hi[i]) {
      return Status::InvalidArgument(
          "optimistic value: feature " + std::to_string(i) +
          " needs a finite weight and lo <= hi (got lo = " +
          std::to_string(lo[i]) + ", hi = " + std::to_string(hi[i]) + ")");
    }
  }
  for (double v : values) {
    if (!std::isfinite(v)) {
      return Status::InvalidArgument(
          "optimistic value: a visited weight's value is not finite");
    }
  }

  // Algorithm 4, line 2: max wᵀv over the box, columns v_1..v_d
  GlpProblem lp = NewSilentProblem();
  glp_set_obj_dir(lp.get(), GLP_MAX);
  glp_add_cols(lp.get(), d);
  for (int i = 0; i < d; ++i) {
    const bool has_lo = std::isfinite(lo[i]);
    const bool has_hi = std::isfinite(hi[i]);
    const int type = lo[i] == hi[i]     ? GLP_FX
                     : has_lo && has_hi ? GLP_DB
                     : has_lo           ? GLP_LO
                     : has_hi           ? GLP_UP
                                        : GLP_FR;
    glp_set_col_bnds(lp.get(), i + 1, type, has_lo ? lo[i] : 0.0,
                     has_hi ? hi[i] : 0.0);
    glp_set_obj_coef(lp.get(), i + 1, w[i]);
  }
  // s.t. W_jᵀv ≤ V_j for every visited weight
  const int m = static_cast<int>(weights.size());
  Triplets a;
  if (m > 0) glp_add_rows(lp.get(), m);
  for (int j = 0; j < m; ++j) {
    glp_set_row_bnds(lp.get(), j + 1, GLP_UP, 0.0, values[j]);
    for (int i = 0; i < d; ++i) a.Add(j + 1, i + 1, weights[j][i]);
  }
  a.LoadInto(lp.get());
  DSF_RETURN_IF_ERROR(SolveLp(lp.get(), "optimistic value"));
  return glp_get_obj_val(lp.get());
}

StatusOr<WorstCase> WorstCaseWeight(std::span<const std::vector<double>> values,
                                    int d) {
  if (d < 1) {
    return Status::InvalidArgument("worst-case weight needs d >= 1, got " +
                                   std::to_string(d));
  }
  if (values.empty()) {
    return Status::InvalidArgument(
        "worst-case weight needs at least one value vector");
  }
  DSF_RETURN_IF_ERROR(CheckVectors(values, d, "value vector"));

  // Algorithm 5, line 5: columns w_1..w_d ≥ 0 and t free; min t
  GlpProblem lp = NewSilentProblem();
  glp_set_obj_dir(lp.get(), GLP_MIN);
  glp_add_cols(lp.get(), d + 1);
  for (int i = 0; i < d; ++i) {
    glp_set_col_bnds(lp.get(), i + 1, GLP_LO, 0.0, 0.0);
  }
  glp_set_col_bnds(lp.get(), d + 1, GLP_FR, 0.0, 0.0);
  glp_set_obj_coef(lp.get(), d + 1, 1.0);
  // s.t. v_jᵀw − t ≤ 0 for every j, and Σw = 1
  const int n = static_cast<int>(values.size());
  glp_add_rows(lp.get(), n + 1);
  Triplets a;
  for (int j = 0; j < n; ++j) {
    glp_set_row_bnds(lp.get(), j + 1, GLP_UP, 0.0, 0.0);
    for (int i = 0; i < d; ++i) a.Add(j + 1, i + 1, values[j][i]);
    a.Add(j + 1, d + 1, -1.0);
  }
  glp_set_row_bnds(lp.get(), n + 1, GLP_FX, 1.0, 1.0);
  for (int i = 0; i < d; ++i) a.Add(n + 1, i + 1, 1.0);
  a.LoadInto(lp.get());
  DSF_RETURN_IF_ERROR(SolveLp(lp.get(), "worst-case weight"));

  WorstCase result;
  result.w.resize(d);
  for (int i = 0; i < d; ++i) result.w[i] = glp_get_col_prim(lp.get(), i + 1);
  ProjectOntoSimplex(result.w);
  result.value = SmpValue(values, result.w);
  return result;
}

}  // namespace dsf
