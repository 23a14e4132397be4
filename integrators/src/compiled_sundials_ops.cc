#include "compiled_sundials_ops.h"

#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <stdexcept>

namespace recap::integrators::internal {
namespace {

// ---------------------------------------------------------------------------------------
// Vectors. The special cases of N_VLinearSum are SUNDIALS' own, tested in the same order:
// they round differently (c (x + y) is not c x + c y), and matching them keeps every result
// bit-identical to the library's.

// CVODE calls these about 40 times a step on vectors of 27: with AVX2 (where the machine has
// it; never FMA, which would round a x + y differently) they take fewer instructions, with
// the same bits (element by element, no reduction).
#define RECAP_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))

sunindextype Length(N_Vector v) { return NV_LENGTH_S(v); }
double* Values(N_Vector v) { return NV_DATA_S(v); }

RECAP_VECTOR_CLONES void LinearSum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  const double* yd = Values(y);
  double* zd = Values(z);
  if (b == 1.0 && z == y) {  // y <- a x + y
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] += a * xd[i];
  } else if (a == 1.0 && z == x) {  // x <- b y + x
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] += b * yd[i];
  } else if (a == 1.0 && b == 1.0) {
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
  } else if (a == 1.0 && b == -1.0) {
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] - yd[i];
  } else if (a == -1.0 && b == 1.0) {
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = yd[i] - xd[i];
  } else if (a == 1.0) {  // b y + x
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = (b * yd[i]) + xd[i];
  } else if (b == 1.0) {  // a x + y
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = (a * xd[i]) + yd[i];
  } else if (a == -1.0) {  // b y - x
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = (b * yd[i]) - xd[i];
  } else if (b == -1.0) {  // a x - y
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = (a * xd[i]) - yd[i];
  } else if (a == b) {
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
  } else if (a == -b) {
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
  } else {
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = (a * xd[i]) + (b * yd[i]);
  }
}

// SUNDIALS' fused operations are off for serial vectors, so the library runs them as passes
// of N_VScale and N_VLinearSum. These are those passes without a call each, element by
// element in the same order: the same bits, even where z is one of the inputs (each pass
// reads and writes element i only). Every special case of N_VLinearSum the passes would take
// rounds as fl(fl(a x) + y), which is what they compute: multiplying by 1 or -1 is exact.
//   z = c_0 X_0 + c_1 X_1 + ... (summed in that order)
RECAP_VECTOR_CLONES int LinearCombination(int nvec, double* c, N_Vector* X, N_Vector z) {
  const sunindextype n = Length(z);
  double* zd = Values(z);
  const double c0 = c[0];
  const double* x0 = Values(X[0]);
  #pragma GCC ivdep
  for (sunindextype i = 0; i < n; ++i) zd[i] = c0 * x0[i];
  for (int k = 1; k < nvec; ++k) {
    const double ck = c[k];
    const double* xk = Values(X[k]);
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] += ck * xk[i];
  }
  return 0;
}

//   Z_k = a_k x + Y_k, for k = 0, 1, ... in that order.
RECAP_VECTOR_CLONES int ScaleAddMulti(int nvec, double* a, N_Vector x, N_Vector* Y,
                                      N_Vector* Z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  for (int k = 0; k < nvec; ++k) {
    const double ak = a[k];
    const double* yd = Values(Y[k]);
    double* zd = Values(Z[k]);
    #pragma GCC ivdep
    for (sunindextype i = 0; i < n; ++i) zd[i] = (ak * xd[i]) + yd[i];
  }
  return 0;
}

void Const(double c, N_Vector z) {
  const sunindextype n = Length(z);
  double* zd = Values(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}

void Prod(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  const double* yd = Values(y);
  double* zd = Values(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] * yd[i];
}

void Div(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  const double* yd = Values(y);
  double* zd = Values(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] / yd[i];
}

// SUNDIALS copies for c = 1 and negates for c = -1: the same bits as c x.
RECAP_VECTOR_CLONES void Scale(double c, N_Vector x, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  double* zd = Values(z);
#pragma GCC ivdep
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}

void Abs(N_Vector x, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  double* zd = Values(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]);
}

void Inv(N_Vector x, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  double* zd = Values(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
}

void AddConst(N_Vector x, double b, N_Vector z) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  double* zd = Values(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + b;
}

// Reductions keep SUNDIALS' sequential order (the compiler does not reorder them).
double DotProd(N_Vector x, N_Vector y) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  const double* yd = Values(y);
  double sum = 0.0;
  for (sunindextype i = 0; i < n; ++i) sum += xd[i] * yd[i];
  return sum;
}

double MaxNorm(N_Vector x) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  double max = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    if (std::abs(xd[i]) > max) max = std::abs(xd[i]);
  }
  return max;
}

double WeightedSquareSum(N_Vector x, N_Vector w) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  const double* wd = Values(w);
  double sum = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    const double product = xd[i] * wd[i];
    sum += product * product;
  }
  return sum;
}

double WrmsNorm(N_Vector x, N_Vector w) {
  return std::sqrt(WeightedSquareSum(x, w) / static_cast<double>(Length(x)));
}

double Min(N_Vector x) {
  const sunindextype n = Length(x);
  const double* xd = Values(x);
  double min = xd[0];
  for (sunindextype i = 1; i < n; ++i) {
    if (xd[i] < min) min = xd[i];
  }
  return min;
}

// ---------------------------------------------------------------------------------------
// Dense matrices (column-major, the columns contiguous in one array of ldata = M N values).

bool SameShape(SUNMatrix a, SUNMatrix b) {
  return SUNMatGetID(a) == SUNMATRIX_DENSE && SUNMatGetID(b) == SUNMATRIX_DENSE &&
         SM_ROWS_D(a) == SM_ROWS_D(b) && SM_COLUMNS_D(a) == SM_COLUMNS_D(b);
}

int Zero(SUNMatrix a) {
  double* data = SM_DATA_D(a);
  const sunindextype n = SM_LDATA_D(a);
  for (sunindextype i = 0; i < n; ++i) data[i] = 0.0;
  return SUNMAT_SUCCESS;
}

// CVODE forms I - gamma J with these at each Newton set-up (on 27 x 27 for a capture run).
RECAP_VECTOR_CLONES int Copy(SUNMatrix a, SUNMatrix b) {  // b <- a
  if (!SameShape(a, b)) return SUNMAT_ILL_INPUT;
  const double* from = SM_DATA_D(a);
  double* to = SM_DATA_D(b);
  const sunindextype n = SM_LDATA_D(a);
#pragma GCC ivdep
  for (sunindextype i = 0; i < n; ++i) to[i] = from[i];
  return SUNMAT_SUCCESS;
}

RECAP_VECTOR_CLONES int ScaleAdd(double c, SUNMatrix a, SUNMatrix b) {  // a <- c a + b
  if (!SameShape(a, b)) return SUNMAT_ILL_INPUT;
  double* ad = SM_DATA_D(a);
  const double* bd = SM_DATA_D(b);
  const sunindextype n = SM_LDATA_D(a);
#pragma GCC ivdep
  for (sunindextype i = 0; i < n; ++i) ad[i] = c * ad[i] + bd[i];
  return SUNMAT_SUCCESS;
}

// The whole array scaled in one pass, then the diagonal: each element still c a, + 1 on
// the diagonal.
RECAP_VECTOR_CLONES int ScaleAddIdentity(double c, SUNMatrix a) {  // a <- c a + I
  const sunindextype rows = SM_ROWS_D(a);
  const sunindextype columns = SM_COLUMNS_D(a);
  double* data = SM_DATA_D(a);
  const sunindextype n = rows * columns;
  for (sunindextype i = 0; i < n; ++i) data[i] *= c;
  const sunindextype diagonal = rows < columns ? rows : columns;
  for (sunindextype j = 0; j < diagonal; ++j) data[j * rows + j] += 1.0;
  return SUNMAT_SUCCESS;
}

void SetDenseMatrixOps(SUNMatrix_Ops ops) noexcept;

// Called from C inside the solver (CVLS clones its saved Jacobian): throws nothing.
SUNMatrix Clone(SUNMatrix a) {
  SUNMatrix b = SUNDenseMatrix(SM_ROWS_D(a), SM_COLUMNS_D(a), a->sunctx);
  if (b != nullptr) SetDenseMatrixOps(b->ops);
  return b;
}

void SetDenseMatrixOps(SUNMatrix_Ops ops) noexcept {
  ops->clone = Clone;
  ops->zero = Zero;
  ops->copy = Copy;
  ops->scaleadd = ScaleAdd;
  ops->scaleaddi = ScaleAddIdentity;
}

}  // namespace

void InstallCompiledVectorOps(N_Vector vector) {
  if (N_VGetVectorID(vector) != SUNDIALS_NVEC_SERIAL) {
    throw std::logic_error("InstallCompiledVectorOps: not a serial N_Vector");
  }
  N_Vector_Ops ops = vector->ops;
  ops->nvlinearsum = LinearSum;
  ops->nvlinearcombination = LinearCombination;
  ops->nvscaleaddmulti = ScaleAddMulti;
  ops->nvconst = Const;
  ops->nvprod = Prod;
  ops->nvdiv = Div;
  ops->nvscale = Scale;
  ops->nvabs = Abs;
  ops->nvinv = Inv;
  ops->nvaddconst = AddConst;
  ops->nvdotprod = DotProd;
  ops->nvdotprodlocal = DotProd;
  ops->nvmaxnorm = MaxNorm;
  ops->nvmaxnormlocal = MaxNorm;
  ops->nvwrmsnorm = WrmsNorm;
  ops->nvwsqrsumlocal = WeightedSquareSum;
  ops->nvmin = Min;
  ops->nvminlocal = Min;
}

void InstallCompiledDenseMatrixOps(SUNMatrix matrix) {
  if (SUNMatGetID(matrix) != SUNMATRIX_DENSE) {
    throw std::logic_error("InstallCompiledDenseMatrixOps: not a SUNDenseMatrix");
  }
  SetDenseMatrixOps(matrix->ops);
}

}  // namespace recap::integrators::internal
