// The answer's uncertainty: the covariance of the estimated parameters (in Jacobi-scaled
// coordinates, with the parameters a rank-deficient Jacobian cannot separate named), the
// estimates in physical units, their correlations and the combinations the log determines.
#include <ceres/manifold.h>
#include <fmt/core.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "estimator_parts.h"

namespace recap::estimation::internal {
namespace {

// x + diag(scale) delta: a block's tangent space in scaled coordinates (for the covariance).
class ScaledManifold : public ceres::Manifold {
 public:
  explicit ScaledManifold(const Eigen::VectorXd& scale) : scale_(scale) {}
  int AmbientSize() const override { return static_cast<int>(scale_.size()); }
  int TangentSize() const override { return static_cast<int>(scale_.size()); }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    for (int i = 0; i < scale_.size(); ++i) x_plus_delta[i] = x[i] + scale_(i) * delta[i];
    return true;
  }
  bool PlusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::MatrixXd>(jacobian, scale_.size(), scale_.size()) = scale_.asDiagonal();
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    for (int i = 0; i < scale_.size(); ++i) y_minus_x[i] = (y[i] - x[i]) / scale_(i);
    return true;
  }
  bool MinusJacobian(const double*, double* jacobian) const override {
    Eigen::Map<Eigen::MatrixXd>(jacobian, scale_.size(), scale_.size()) =
        scale_.cwiseInverse().asDiagonal();
    return true;
  }

 private:
  Eigen::VectorXd scale_;
};

}  // namespace

ParameterCovariance AnswerCovariance(ceres::Problem* problem, Fit& answer,
                                     const EstimationOptions& options) {
  std::array<double, kNumParameters>& theta = answer.theta;
  std::vector<std::array<double, 6>>& states = answer.states;
  ParameterCovariance out;
  const int ne = static_cast<int>(options.estimate.size());
  Eigen::MatrixXd& cov = out.cov;
  cov = Eigen::MatrixXd::Constant(ne, ne, NAN);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.num_threads = 1;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int a = 0; a < ne; ++a) {
    for (int b = a; b < ne; ++b) {
      blocks.emplace_back(&theta[static_cast<int>(options.estimate[a])],
                          &theta[static_cast<int>(options.estimate[b])]);
    }
  }
  auto read_covariance = [&](const ceres::Covariance& from) {
    for (int a = 0; a < ne; ++a) {
      for (int b = 0; b < ne; ++b) {
        double v = NAN;
        from.GetCovarianceBlock(&theta[static_cast<int>(options.estimate[a])],
                                &theta[static_cast<int>(options.estimate[b])], &v);
        cov(a, b) = v;
      }
    }
  };
  // The Jacobian at the solution, estimated parameters first, then the window states, and
  // its columns' norms. Ceres computes the covariance in each block's tangent space, and a
  // diagonal manifold per block puts that space in Jacobi-scaled coordinates, so that the
  // stiff continuity rows (1000 times a pose) do not make a well-determined problem look
  // rank-deficient to its condition-number test (on the paper-experiment log: 1e-17).
  ceres::CRSMatrix crs;
  ceres::Problem::EvaluateOptions eo;
  for (Parameter p : options.estimate) eo.parameter_blocks.push_back(&theta[static_cast<int>(p)]);
  for (auto& state : states) eo.parameter_blocks.push_back(state.data());
  problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(crs.num_cols, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int i = crs.rows[row]; i < crs.rows[row + 1]; ++i) {
      for (int j = crs.rows[row]; j < crs.rows[row + 1]; ++j) {
        jtj(crs.cols[i], crs.cols[j]) += crs.values[i] * crs.values[j];
      }
    }
  }
  Eigen::VectorXd scale = jtj.diagonal().cwiseSqrt();
  for (int i = 0; i < scale.size(); ++i) scale(i) = scale(i) > 0 ? 1.0 / scale(i) : 1.0;
  {
    int column = 0;
    for (double* block : eo.parameter_blocks) {
      const int size = problem->ParameterBlockSize(block);
      problem->SetManifold(block, new ScaledManifold(scale.segment(column, size)));
      column += size;
    }
  }
  bool& have_covariance = out.have;
  have_covariance = covariance.Compute(blocks, problem);
  std::vector<Parameter>& degenerate = out.degenerate;
  if (have_covariance) {
    read_covariance(covariance);
  } else {
    // Name the parameters in the Jacobian's null space (columns scaled to unit norm).
    const Eigen::MatrixXd normalized = scale.asDiagonal() * jtj * scale.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(normalized);
    const double top = eig.eigenvalues().maxCoeff();
    for (int v = 0; v < eig.eigenvalues().size(); ++v) {
      if (eig.eigenvalues()(v) > 1e-10 * top) continue;
      // A null direction that involves the parameters at all (in the scaled coordinates),
      // read back in the parameters' own coordinates (log m, log I, mu, log K, log C: all
      // relative), where the joint scaling of m, I, K and C is (1, 1, 0, 1, 1).
      const Eigen::VectorXd u = eig.eigenvectors().col(v);
      if (u.head(ne).norm() < 0.1) continue;  // only window states (no parameter)
      const Eigen::VectorXd direction = (u.array() * scale.array()).head(ne).matrix();
      const double largest = direction.cwiseAbs().maxCoeff();
      for (int a = 0; a < ne; ++a) {
        if (std::abs(direction(a)) > 0.1 * largest &&
            std::find(degenerate.begin(), degenerate.end(), options.estimate[a]) ==
                degenerate.end()) {
          degenerate.push_back(options.estimate[a]);
        }
      }
    }
    std::sort(degenerate.begin(), degenerate.end());
    if (degenerate.empty()) degenerate = options.estimate;
    out.notes.push_back(fmt::format(
        "the Jacobian is rank-deficient: the log cannot separate {} (e.g. scaling mass, "
        "inertia, stiffness and damping together leaves the motion unchanged; friction needs "
        "slip)",
        JoinNames(degenerate)));
    // The others are still determined (they lie off the null space): their sds come from the
    // pseudo-inverse of J^T J, whose null space holds the degenerate combination.
    ceres::Covariance::Options po = co;
    po.null_space_rank = -1;
    po.min_reciprocal_condition_number = 1e-14;
    ceres::Covariance pseudo(po);
    if (degenerate.size() < options.estimate.size() && pseudo.Compute(blocks, problem)) {
      read_covariance(pseudo);
      have_covariance = true;
    }
  }
  return out;
}

std::vector<ParameterEstimate> ParameterEstimates(const Fit& answer,
                                                  const ParameterCovariance& covariance,
                                                  const EstimationOptions& options,
                                                  const PhysicalParams& truth, bool converged,
                                                  std::vector<std::string>& notes) {
  const std::array<double, kNumParameters>& theta = answer.theta;
  const Eigen::MatrixXd& cov = covariance.cov;
  const std::vector<Parameter>& degenerate = covariance.degenerate;
  const bool have_covariance = covariance.have;
  const int ne = static_cast<int>(options.estimate.size());
  std::vector<ParameterEstimate> parameters;
  for (int a = 0; a < ne; ++a) {
    const Parameter p = options.estimate[a];
    const int i = static_cast<int>(p);
    ParameterEstimate e;
    e.parameter = p;
    e.truth = Get(truth, p);
    const double value = IsLogParameter(p) ? std::exp(theta[i]) : theta[i];
    const double sd_internal = std::sqrt(std::max(0.0, cov(a, a)));
    const double sd = IsLogParameter(p) ? value * sd_internal : sd_internal;  // delta method
    if (std::find(degenerate.begin(), degenerate.end(), p) != degenerate.end()) {
      e.identifiable = false;
      e.reason = "rank-deficient Jacobian";
    } else if (!have_covariance) {
      e.value = value;  // identifiable, but its sd needs the full covariance
    } else if (!(sd <= std::abs(value))) {
      e.identifiable = false;
      e.reason = fmt::format("relative sd {:.3g} > 1", sd / std::abs(value));
      notes.push_back(fmt::format("{} is not identifiable from this log: {}",
                                         ParameterName(p), e.reason));
    } else {
      e.value = value;
      e.sd = sd;
    }
    if (!converged) {
      // Where the solver stopped is not an estimate, and its covariance is not the
      // uncertainty of one: give the value in words only. Whether the log could identify
      // the parameter is not known either.
      e.converged = false;
      e.identifiable = false;
      e.reason = fmt::format("the fit did not converge (stopped at {:.4g})", value);
      e.value = NAN;
      e.sd = NAN;
    }
    parameters.push_back(e);
  }
  return parameters;
}

Eigen::MatrixXd Correlation(const std::vector<ParameterEstimate>& parameters,
                            const ParameterCovariance& covariance) {
  const Eigen::MatrixXd& cov = covariance.cov;
  const int ne = static_cast<int>(parameters.size());
  Eigen::MatrixXd correlation = Eigen::MatrixXd::Constant(ne, ne, NAN);
  for (int a = 0; a < ne; ++a) {
    for (int b = 0; b < ne; ++b) {
      if (parameters[a].identifiable && parameters[b].identifiable &&
          covariance.have) {
        correlation(a, b) = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));
      }
    }
  }
  return correlation;
}

std::vector<DeterminedCombination> DeterminedCombinations(
    const std::vector<ParameterEstimate>& parameters, const Eigen::MatrixXd& correlation) {
  const int ne = static_cast<int>(parameters.size());
  std::vector<DeterminedCombination> combinations;
  for (int a = 0; a < ne; ++a) {
    for (int b = a + 1; b < ne; ++b) {
      const double rho = correlation(a, b);
      if (!(std::abs(rho) > 0.95)) continue;
      const ParameterEstimate& pa = parameters[a];
      const ParameterEstimate& pb = parameters[b];
      DeterminedCombination d;
      d.a = pa.parameter;
      d.b = pb.parameter;
      d.correlation = rho;
      d.ratio = rho > 0;
      d.value = d.ratio ? pa.value / pb.value : pa.value * pb.value;
      const double ra = pa.sd / std::abs(pa.value), rb = pb.sd / std::abs(pb.value);
      d.relative_sd =
          std::sqrt(std::max(0.0, ra * ra + rb * rb + (d.ratio ? -2.0 : 2.0) * rho * ra * rb));
      combinations.push_back(d);
    }
  }
  return combinations;
}

}  // namespace recap::estimation::internal
