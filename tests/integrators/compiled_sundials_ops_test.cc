// The compiled vector and matrix operations (integrators/src/compiled_sundials_ops.h) against
// SUNDIALS' own serial and dense implementations, called directly: the same bits in every
// case, on the vectors the solvers clone as well as on the ones recap makes.
#include "compiled_sundials_ops.h"

#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <bit>
#include <cstdint>
#include <random>
#include <vector>

namespace recap::integrators::internal {
namespace {

class CompiledSundialsOps : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override { ASSERT_EQ(SUNContext_Create(nullptr, &context_), 0); }
  void TearDown() override {
    for (N_Vector v : vectors_) N_VDestroy(v);
    for (SUNMatrix m : matrices_) SUNMatDestroy(m);
    SUNContext_Free(&context_);
  }

  // A serial vector of the test's length with random entries of mixed sign and magnitude
  // (and one exact zero), with the compiled operations or the library's.
  N_Vector Random(bool compiled) {
    N_Vector v = N_VNew_Serial(GetParam(), context_);
    vectors_.push_back(v);
    if (compiled) InstallCompiledVectorOps(v);
    std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
    std::uniform_int_distribution<int> exponent(-12, 6);
    for (int i = 0; i < GetParam(); ++i) {
      NV_Ith_S(v, i) = i == 1 ? 0.0 : std::ldexp(mantissa(rng_), exponent(rng_));
    }
    return v;
  }
  N_Vector CopyOf(N_Vector x, bool compiled) {
    N_Vector v = N_VNew_Serial(NV_LENGTH_S(x), context_);
    vectors_.push_back(v);
    if (compiled) InstallCompiledVectorOps(v);
    for (int i = 0; i < NV_LENGTH_S(x); ++i) NV_Ith_S(v, i) = NV_Ith_S(x, i);
    return v;
  }
  SUNMatrix RandomMatrix(int rows, int columns) {
    SUNMatrix m = SUNDenseMatrix(rows, columns, context_);
    matrices_.push_back(m);
    std::uniform_real_distribution<double> entry(-3.0, 3.0);
    for (sunindextype k = 0; k < SM_LDATA_D(m); ++k) SM_DATA_D(m)[k] = entry(rng_);
    return m;
  }
  SUNMatrix CopyOf(SUNMatrix a) {
    SUNMatrix m = SUNDenseMatrix(SM_ROWS_D(a), SM_COLUMNS_D(a), context_);
    matrices_.push_back(m);
    for (sunindextype k = 0; k < SM_LDATA_D(a); ++k) SM_DATA_D(m)[k] = SM_DATA_D(a)[k];
    return m;
  }

  static void ExpectSameBits(N_Vector expected, N_Vector actual, const char* what) {
    for (int i = 0; i < NV_LENGTH_S(expected); ++i) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(NV_Ith_S(expected, i)),
                std::bit_cast<std::uint64_t>(NV_Ith_S(actual, i)))
          << what << " component " << i << ": " << NV_Ith_S(expected, i) << " vs "
          << NV_Ith_S(actual, i);
    }
  }
  static void ExpectSameBits(double expected, double actual, const char* what) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(expected), std::bit_cast<std::uint64_t>(actual))
        << what << ": " << expected << " vs " << actual;
  }
  static void ExpectSameBits(SUNMatrix expected, SUNMatrix actual, const char* what) {
    for (sunindextype k = 0; k < SM_LDATA_D(expected); ++k) {
      EXPECT_EQ(std::bit_cast<std::uint64_t>(SM_DATA_D(expected)[k]),
                std::bit_cast<std::uint64_t>(SM_DATA_D(actual)[k]))
          << what << " entry " << k;
    }
  }

  SUNContext context_ = nullptr;
  std::mt19937_64 rng_{20261223};
  std::vector<N_Vector> vectors_;
  std::vector<SUNMatrix> matrices_;
};

// Every special case of N_VLinearSum (a or b equal to 1 or -1, a = b, a = -b, the general
// one), with z a third vector, x or y.
TEST_P(CompiledSundialsOps, LinearSumIsTheLibrarysToTheLastBitInEveryCase) {
  const std::vector<double> coefficients = {1.0, -1.0, 0.3, -0.3, 2.5, 0.0, -7.25e-3};
  enum class Target { kThird, kX, kY };
  for (double a : coefficients) {
    for (double b : coefficients) {
      for (Target target : {Target::kThird, Target::kX, Target::kY}) {
        N_Vector x = Random(false);
        N_Vector y = Random(false);
        N_Vector z = Random(false);
        N_Vector cx = CopyOf(x, true);
        N_Vector cy = CopyOf(y, true);
        N_Vector cz = CopyOf(z, true);
        N_Vector out = target == Target::kX ? x : target == Target::kY ? y : z;
        N_Vector compiled_out = target == Target::kX ? cx : target == Target::kY ? cy : cz;
        N_VLinearSum_Serial(a, x, b, y, out);
        N_VLinearSum(a, cx, b, cy, compiled_out);
        SCOPED_TRACE(::testing::Message() << "a = " << a << ", b = " << b << ", target "
                                          << static_cast<int>(target));
        ExpectSameBits(out, compiled_out, "linear sum");
      }
    }
  }
}

// The fused operations against the library's own way of running them on a serial vector
// (passes of N_VScale and N_VLinearSum), with the output a separate vector or one of the
// inputs, for 1-5 vectors and coefficients that take N_VLinearSum's special cases.
TEST_P(CompiledSundialsOps, FusedOperationsAreTheLibrarysPassesToTheLastBit) {
  const std::vector<double> coefficients = {1.0, -1.0, 0.3, -7.25e-3, 0.0, 2.5};
  enum class Output { kSeparate, kFirstInput, kLastInput };
  for (int nvec = 1; nvec <= 5; ++nvec) {
    for (Output output : {Output::kSeparate, Output::kFirstInput, Output::kLastInput}) {
      SCOPED_TRACE(::testing::Message() << nvec << " vectors, output " << static_cast<int>(output));
      std::vector<double> c(static_cast<std::size_t>(nvec));
      for (int k = 0; k < nvec; ++k) c[k] = coefficients[(k + nvec) % coefficients.size()];
      std::vector<N_Vector> library, compiled;
      for (int k = 0; k < nvec; ++k) {
        library.push_back(Random(false));
        compiled.push_back(CopyOf(library.back(), true));
      }
      N_Vector z = Random(false);
      N_Vector cz = CopyOf(z, true);
      if (output == Output::kFirstInput) z = library.front(), cz = compiled.front();
      if (output == Output::kLastInput) z = library.back(), cz = compiled.back();
      ASSERT_EQ(N_VLinearCombination(nvec, c.data(), library.data(), z), 0);
      ASSERT_EQ(N_VLinearCombination(nvec, c.data(), compiled.data(), cz), 0);
      ExpectSameBits(z, cz, "linear combination");

      // Z_k = a_k x + Y_k, with Z_k a separate vector, Y_k itself, or (last) x itself.
      N_Vector x = Random(false);
      N_Vector cx = CopyOf(x, true);
      std::vector<N_Vector> y, cy, out, cout;
      for (int k = 0; k < nvec; ++k) {
        y.push_back(Random(false));
        cy.push_back(CopyOf(y.back(), true));
        out.push_back(Random(false));
        cout.push_back(CopyOf(out.back(), true));
      }
      if (output == Output::kFirstInput) out = y, cout = cy;
      if (output == Output::kLastInput) out.back() = x, cout.back() = cx;
      ASSERT_EQ(N_VScaleAddMulti(nvec, c.data(), x, y.data(), out.data()), 0);
      ASSERT_EQ(N_VScaleAddMulti(nvec, c.data(), cx, cy.data(), cout.data()), 0);
      for (int k = 0; k < nvec; ++k) ExpectSameBits(out[k], cout[k], "scale-add multi");
    }
  }
}

TEST_P(CompiledSundialsOps, ElementwiseOperationsAndReductionsAreTheLibrarys) {
  N_Vector x = Random(false);
  N_Vector y = Random(false);
  N_VAbs_Serial(y, y);
  N_VAddConst_Serial(y, 0.5, y);  // positive: a weight vector and a safe divisor
  N_Vector cx = CopyOf(x, true);
  N_Vector cy = CopyOf(y, true);
  N_Vector z = Random(false);
  N_Vector cz = CopyOf(z, true);

  for (double c : {1.0, -1.0, 0.37, 0.0}) {
    N_VScale_Serial(c, x, z);
    N_VScale(c, cx, cz);
    ExpectSameBits(z, cz, "scale");
  }
  N_Vector x_in_place = CopyOf(x, false);
  N_Vector cx_in_place = CopyOf(x, true);
  N_VScale_Serial(-2.5, x_in_place, x_in_place);
  N_VScale(-2.5, cx_in_place, cx_in_place);
  ExpectSameBits(x_in_place, cx_in_place, "scale in place");

  N_VProd_Serial(x, y, z);
  N_VProd(cx, cy, cz);
  ExpectSameBits(z, cz, "product");
  N_VDiv_Serial(x, y, z);
  N_VDiv(cx, cy, cz);
  ExpectSameBits(z, cz, "quotient");
  N_VAbs_Serial(x, z);
  N_VAbs(cx, cz);
  ExpectSameBits(z, cz, "absolute value");
  N_VInv_Serial(y, z);
  N_VInv(cy, cz);
  ExpectSameBits(z, cz, "inverse");
  N_VAddConst_Serial(x, -0.125, z);
  N_VAddConst(cx, -0.125, cz);
  ExpectSameBits(z, cz, "added constant");
  N_VConst_Serial(3.5, z);
  N_VConst(3.5, cz);
  ExpectSameBits(z, cz, "constant");

  ExpectSameBits(N_VDotProd_Serial(x, y), N_VDotProd(cx, cy), "dot product");
  ExpectSameBits(N_VMaxNorm_Serial(x), N_VMaxNorm(cx), "max norm");
  ExpectSameBits(N_VWrmsNorm_Serial(x, y), N_VWrmsNorm(cx, cy), "WRMS norm");
  ExpectSameBits(N_VWSqrSumLocal_Serial(x, y), N_VWSqrSumLocal(cx, cy), "weighted squares");
  ExpectSameBits(N_VMin_Serial(x), N_VMin(cx), "minimum");
  ExpectSameBits(N_VMin_Serial(x), N_VMinLocal(cx), "local minimum");
}

// CVODE and ARKODE make their vectors by cloning the ones recap hands them: a clone (and a
// clone of a clone) must carry the compiled operations, and so must a clone of the matrix
// (CVODE's saved Jacobian).
TEST_P(CompiledSundialsOps, ClonesCarryTheCompiledOperations) {
  N_Vector v = Random(true);
  N_Vector clone = N_VClone(v);
  vectors_.push_back(clone);
  N_Vector grandchild = N_VClone(clone);
  vectors_.push_back(grandchild);
  EXPECT_EQ(grandchild->ops->nvlinearsum, v->ops->nvlinearsum);
  EXPECT_EQ(grandchild->ops->nvwrmsnorm, v->ops->nvwrmsnorm);
  EXPECT_NE(grandchild->ops->nvlinearsum, &N_VLinearSum_Serial);
  EXPECT_EQ(N_VGetLength(grandchild), GetParam());

  SUNMatrix a = RandomMatrix(GetParam(), GetParam());
  InstallCompiledDenseMatrixOps(a);
  SUNMatrix b = SUNMatClone(a);
  matrices_.push_back(b);
  EXPECT_EQ(b->ops->scaleaddi, a->ops->scaleaddi);
  EXPECT_EQ(b->ops->copy, a->ops->copy);
  EXPECT_NE(b->ops->copy, &SUNMatCopy_Dense);
}

// The operations CVODE's linear-solver interface applies to the iteration matrix: copy,
// zero, c A + I and c A + B, on square and on rectangular matrices.
TEST_P(CompiledSundialsOps, DenseMatrixOperationsAreTheLibrarys) {
  const int n = GetParam();
  for (int columns : {n, n + 2}) {
    SUNMatrix a = RandomMatrix(n, columns);
    SUNMatrix b = RandomMatrix(n, columns);
    SUNMatrix ca = CopyOf(a);
    SUNMatrix cb = CopyOf(b);
    InstallCompiledDenseMatrixOps(ca);
    InstallCompiledDenseMatrixOps(cb);

    EXPECT_EQ(SUNMatScaleAddI_Dense(-0.731, a), SUNMAT_SUCCESS);
    EXPECT_EQ(SUNMatScaleAddI(-0.731, ca), SUNMAT_SUCCESS);
    ExpectSameBits(a, ca, "c A + I");
    EXPECT_EQ(SUNMatScaleAdd_Dense(1.9, a, b), SUNMAT_SUCCESS);
    EXPECT_EQ(SUNMatScaleAdd(1.9, ca, cb), SUNMAT_SUCCESS);
    ExpectSameBits(a, ca, "c A + B");
    EXPECT_EQ(SUNMatCopy_Dense(a, b), SUNMAT_SUCCESS);
    EXPECT_EQ(SUNMatCopy(ca, cb), SUNMAT_SUCCESS);
    ExpectSameBits(b, cb, "copy");
    EXPECT_EQ(SUNMatZero(ca), SUNMAT_SUCCESS);
    for (sunindextype k = 0; k < SM_LDATA_D(ca); ++k) EXPECT_EQ(SM_DATA_D(ca)[k], 0.0);
  }
  // Shapes that do not match are refused, as the library refuses them.
  SUNMatrix square = RandomMatrix(n, n);
  SUNMatrix wide = RandomMatrix(n, n + 1);
  InstallCompiledDenseMatrixOps(square);
  EXPECT_EQ(SUNMatCopy_Dense(square, wide), SUNMAT_ILL_INPUT);
  EXPECT_EQ(SUNMatCopy(square, wide), SUNMAT_ILL_INPUT);
  EXPECT_EQ(SUNMatScaleAdd(2.0, square, wide), SUNMAT_ILL_INPUT);
}

// 27: the capture ODE's Newton system; 6: its quadratures; 1 and 5: loop edges.
INSTANTIATE_TEST_SUITE_P(Lengths, CompiledSundialsOps, ::testing::Values(1, 5, 6, 27));

}  // namespace
}  // namespace recap::integrators::internal
