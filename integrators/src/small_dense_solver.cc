#include "small_dense_solver.h"

#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <cmath>
#include <new>
#include <utility>
#include <vector>

namespace recap::integrators::internal {

// The LU's kernels as AVX2 clones where the machine has it (never FMA): the same bits,
// fewer instructions (as compiled_sundials_ops.cc's vector operations).
#define RECAP_SOLVER_CLONES __attribute__((target_clones("avx2", "default")))

namespace {

// One step of P A = L U at column k (partial pivoting); false at an exactly zero pivot.
// The pivot's reciprocal is kept for the solves: they multiply by it where they would divide,
// and a division's latency (about four multiplications') sits on the back substitution's
// chain of dependent steps, many solves to a factorisation.
[[gnu::always_inline]] inline bool EliminationStep(int n, int k, double* __restrict a,
                                                   int* __restrict pivots,
                                                   double* __restrict inverse_pivots) {
  auto at = [a, n](int i, int j) -> double& { return a[static_cast<std::size_t>(j) * n + i]; };
  int p = k;
  double largest = std::abs(at(k, k));
  for (int i = k + 1; i < n; ++i) {
    if (std::abs(at(i, k)) > largest) {
      largest = std::abs(at(i, k));
      p = i;
    }
  }
  pivots[k] = p;
  if (largest == 0.0) return false;
  if (p != k) {
    for (int j = 0; j < n; ++j) std::swap(at(k, j), at(p, j));
  }
  double* __restrict column_k = &at(0, k);
  const double inverse = 1.0 / column_k[k];
  inverse_pivots[k] = inverse;
  for (int i = k + 1; i < n; ++i) column_k[i] *= inverse;
  // The trailing block minus the outer product of L's column and U's row, a column at a
  // time (contiguous: the compiler vectorises the inner loop).
  for (int j = k + 1; j < n; ++j) {
    double* __restrict column_j = &at(0, j);  // never column k
    const double u = column_j[k];
    if (u == 0.0) continue;
    for (int i = k + 1; i < n; ++i) column_j[i] -= column_k[i] * u;
  }
  return true;
}

// L y = P b (L unit lower), then U x = y, for column k of each.
[[gnu::always_inline]] inline void ForwardStep(int n, int k, const double* __restrict lu,
                                               double* __restrict b) {
  const double* __restrict column = lu + static_cast<std::size_t>(k) * n;
  const double y = b[k];
  if (y == 0.0) return;
  for (int i = k + 1; i < n; ++i) b[i] -= column[i] * y;
}
[[gnu::always_inline]] inline void BackStep(int n, int k, const double* __restrict lu,
                                            const double* __restrict inverse_pivots,
                                            double* __restrict b) {
  const double* __restrict column = lu + static_cast<std::size_t>(k) * n;
  b[k] *= inverse_pivots[k];
  const double x = b[k];
  for (int i = 0; i < k; ++i) b[i] -= column[i] * x;
}

// The factorisation and the solve for a size N known at compile time (N = 0: n at run
// time). With N known the compiler unrolls the loops over k and drops the inner loops'
// remainder handling (at 18 unknowns a solve takes 1.2 k instructions instead of 2.9 k); the
// operations and their order are the same, so the same bits.
template <int N>
RECAP_SOLVER_CLONES int FactorKernel(int runtime_n, double* __restrict a, int* __restrict pivots,
                                     double* __restrict inverse_pivots) {
  if constexpr (N > 0) {
#pragma GCC unroll 32
    for (int k = 0; k < N; ++k)
      if (!EliminationStep(N, k, a, pivots, inverse_pivots)) return k + 1;
  } else {
    for (int k = 0; k < runtime_n; ++k)
      if (!EliminationStep(runtime_n, k, a, pivots, inverse_pivots)) return k + 1;
  }
  return 0;
}

template <int N>
RECAP_SOLVER_CLONES void SolveKernel(int runtime_n, const double* __restrict lu,
                                     const int* __restrict pivots,
                                     const double* __restrict inverse_pivots,
                                     double* __restrict b) {
  const int n = N > 0 ? N : runtime_n;
  for (int k = 0; k < n; ++k) {
    if (pivots[k] != k) std::swap(b[k], b[pivots[k]]);
  }
  if constexpr (N > 0) {
#pragma GCC unroll 32
    for (int k = 0; k < N; ++k) ForwardStep(N, k, lu, b);
#pragma GCC unroll 32
    for (int k = N - 1; k >= 0; --k) BackStep(N, k, lu, inverse_pivots, b);
  } else {
    for (int k = 0; k < n; ++k) ForwardStep(n, k, lu, b);
    for (int k = n - 1; k >= 0; --k) BackStep(n, k, lu, inverse_pivots, b);
  }
}

}  // namespace

int FactorInPlace(int n, double* a, std::span<int> pivots, std::span<double> inverse_pivots) {
  return FactorKernel<0>(n, a, pivots.data(), inverse_pivots.data());
}

void SolveInPlace(int n, const double* lu, std::span<const int> pivots,
                  std::span<const double> inverse_pivots, double* b) {
  SolveKernel<0>(n, lu, pivots.data(), inverse_pivots.data(), b);
}

namespace {

// With kinematic pairs (OdeSystem::KinematicPairs: f_i = x_j), row i of A = I - gamma J is
// 1 on the diagonal and c_i = -gamma J_ij (-gamma, or a difference quotient's value of it) at
// column j, exact zeros elsewhere: x_i = b_i - c_i x_j is eliminated before the
// factorisation, which works on the Schur complement of the rest R,
//   S = A_RR - sum over pairs of A_R,i c_i e_j^T,   rhs_R = b_R - A_RK b_K,
// 18 unknowns instead of the capture ODE's 27.
struct Content {
  Content(int n, std::span<const std::pair<int, int>> pairs)
      : n(n),
        pivots(static_cast<std::size_t>(n)),
        inverse_pivots(static_cast<std::size_t>(n)),
        position_in_rest(static_cast<std::size_t>(n), -1) {
    std::vector<bool> eliminated(static_cast<std::size_t>(n), false);
    for (const auto& [i, j] : pairs) eliminated[static_cast<std::size_t>(i)] = true;
    for (const auto& [i, j] : pairs) {
      kinematic.push_back(i);
      partner.push_back(j);
    }
    for (int i = 0; i < n; ++i) {
      if (eliminated[static_cast<std::size_t>(i)]) continue;
      position_in_rest[static_cast<std::size_t>(i)] = static_cast<int>(rest.size());
      rest.push_back(i);
    }
    for (int j : partner) partner_in_rest.push_back(position_in_rest[static_cast<std::size_t>(j)]);
    const std::size_t m = rest.size();
    coefficient.resize(kinematic.size());
    schur.resize(m * m);
    coupling.resize(m * kinematic.size());
    reduced.resize(m);
  }
  int n;
  std::vector<int> pivots;
  std::vector<double> inverse_pivots;  // 1 / U_kk
  std::vector<int> kinematic, partner, partner_in_rest;  // the pairs (i, j), j's place in R
  std::vector<int> rest, position_in_rest;                // R, and each row's place in it
  std::vector<double> coefficient;                        // c_i at the last set-up
  std::vector<double> schur;     // S, then its LU factors (|R| x |R|, column-major)
  std::vector<double> coupling;  // A_RK, a column of |R| per pair
  std::vector<double> reduced;   // rhs_R
  int last_flag = 0;
  // The kernels for |R| (ChooseKernels): compiled for its size, or the general ones.
  void (*solve_rest)(Content&, const double*, double*) = nullptr;
  int (*factor_rest)(int, double*, int*, double*) = nullptr;
};

// Solve's work after the factorisation: rhs_R, the Schur complement's solve, x_K and x_R.
// With M = |R| a template argument (ChooseKernels) the loops over R are unrolled.
template <int M>
RECAP_SOLVER_CLONES void SolveRest(Content& c, const double* bd, double* xd) {
  const int m = M > 0 ? M : static_cast<int>(c.rest.size());
  const int pairs = static_cast<int>(c.kinematic.size());
  // Locals, so that the loops need not reload the vectors' pointers after each store.
  const int* __restrict rest = c.rest.data();
  const int* __restrict kinematic = c.kinematic.data();
  const int* __restrict partner = c.partner_in_rest.data();
  const double* __restrict coefficient = c.coefficient.data();
  const double* __restrict couplings = c.coupling.data();
  double* __restrict y = c.reduced.data();
  for (int ir = 0; ir < m; ++ir) y[ir] = bd[rest[ir]];
  for (int k = 0; k < pairs; ++k) {  // rhs_R = b_R - A_RK b_K
    const double bk = bd[kinematic[k]];
    if (bk == 0.0) continue;
    const double* __restrict coupling = couplings + static_cast<std::size_t>(k) * m;
    for (int ir = 0; ir < m; ++ir) y[ir] -= coupling[ir] * bk;
  }
  SolveKernel<M>(m, c.schur.data(), c.pivots.data(), c.inverse_pivots.data(), y);
  // x_K from b before x_R overwrites b where x and b are the same vector.
  for (int k = 0; k < pairs; ++k) {
    const int i = kinematic[k];
    xd[i] = bd[i] - coefficient[k] * y[partner[k]];
  }
  for (int ir = 0; ir < m; ++ir) xd[rest[ir]] = y[ir];
}

// The capture ODE's Schur complements have 6 + 2 n unknowns for n joints (the base's
// position or velocity, the joint rates, the target's velocity, the servo references):
// fixed-size kernels for arms of up to 8 joints together; any other size (or
// `fixed_size` false) runs the general ones, M = 0.
template <int M>
void UseKernels(Content& c) {
  c.solve_rest = &SolveRest<M>;
  c.factor_rest = &FactorKernel<M>;
}
void ChooseKernels(Content& c, bool fixed_size) {
  switch (fixed_size ? static_cast<int>(c.rest.size()) : 0) {
    case 10: return UseKernels<10>(c);
    case 12: return UseKernels<12>(c);
    case 14: return UseKernels<14>(c);
    case 16: return UseKernels<16>(c);
    case 18: return UseKernels<18>(c);
    case 20: return UseKernels<20>(c);
    case 22: return UseKernels<22>(c);
    default: return UseKernels<0>(c);
  }
}

Content* Get(SUNLinearSolver s) { return static_cast<Content*>(s->content); }

SUNLinearSolver_Type GetType(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID GetId(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int Initialize(SUNLinearSolver s) {
  Get(s)->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

// CVODE forms I - gamma J afresh in A before every set-up, so A may hold the factors: a zero
// pivot is reported as SUNDIALS' dense solver reports it (a positive flag: CVODE retries
// with a smaller step). With kinematic pairs the Schur complement is factorised apart.
int Setup(SUNLinearSolver s, SUNMatrix a) {
  Content* c = Get(s);
  const int n = static_cast<int>(SUNDenseMatrix_Rows(a));
  double* data = SUNDenseMatrix_Data(a);
  if (c->kinematic.empty() || n != c->n) {
    c->last_flag = FactorInPlace(n, data, c->pivots, c->inverse_pivots);
    return c->last_flag;
  }
  const int m = static_cast<int>(c->rest.size());
  const int* rest = c->rest.data();
  for (int jr = 0; jr < m; ++jr) {
    const double* column = data + static_cast<std::size_t>(rest[jr]) * n;
    double* out = &c->schur[static_cast<std::size_t>(jr) * m];
    for (int ir = 0; ir < m; ++ir) out[ir] = column[rest[ir]];
  }
  for (std::size_t k = 0; k < c->kinematic.size(); ++k) {
    const int i = c->kinematic[k];
    const double ci = data[static_cast<std::size_t>(c->partner[k]) * n + i];
    c->coefficient[k] = ci;
    const double* column = data + static_cast<std::size_t>(i) * n;
    double* coupling = &c->coupling[k * m];
    double* out = &c->schur[static_cast<std::size_t>(c->partner_in_rest[k]) * m];
    for (int ir = 0; ir < m; ++ir) {
      coupling[ir] = column[rest[ir]];
      out[ir] -= coupling[ir] * ci;
    }
  }
  c->last_flag = c->factor_rest(m, c->schur.data(), c->pivots.data(), c->inverse_pivots.data());
  return c->last_flag;
}

int Solve(SUNLinearSolver s, SUNMatrix a, N_Vector x, N_Vector b, realtype /*tol*/) {
  Content* c = Get(s);
  const int n = static_cast<int>(SUNDenseMatrix_Rows(a));
  double* xd = N_VGetArrayPointer(x);
  const double* bd = N_VGetArrayPointer(b);
  if (c->kinematic.empty() || n != c->n) {
    if (xd != bd) std::copy(bd, bd + n, xd);
    SolveInPlace(n, SUNDenseMatrix_Data(a), c->pivots, c->inverse_pivots, xd);
    c->last_flag = SUNLS_SUCCESS;
    return SUNLS_SUCCESS;
  }
  c->solve_rest(*c, bd, xd);
  c->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

sunindextype LastFlag(SUNLinearSolver s) { return Get(s)->last_flag; }

int Free(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete Get(s);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

SUNLinearSolver MakeSmallDenseSolver(int size, SUNContext context,
                                     std::span<const std::pair<int, int>> kinematic_pairs,
                                     bool fixed_size_kernels) {
  SUNLinearSolver s = SUNLinSolNewEmpty(context);
  if (s == nullptr) return nullptr;
  s->ops->gettype = GetType;
  s->ops->getid = GetId;
  s->ops->initialize = Initialize;
  s->ops->setup = Setup;
  s->ops->solve = Solve;
  s->ops->lastflag = LastFlag;
  s->ops->free = Free;
  // Plain new (not nothrow) so that a program that replaces operator new/delete, as the
  // allocation tests do, allocates and frees the content with the same pair.
  try {
    auto* content = new Content(size, kinematic_pairs);
    if (!content->kinematic.empty()) ChooseKernels(*content, fixed_size_kernels);
    s->content = content;
  } catch (const std::bad_alloc&) {
    SUNLinSolFreeEmpty(s);
    return nullptr;
  }
  return s;
}

}  // namespace recap::integrators::internal
