// The parts of Estimate() (estimator.cc composes them), shared between the estimator's files:
//   estimation_options.cc  parameter names and coordinates, option validation, ParallelFor
//   impact_windows.cc      impact windows, tilings and the starting guesses
//   window_fit.cc          one fit: the Ceres problem over a tiling, its solves, residuals
//   multistart.cc          every start, the sigma-measuring fit, window-length refits,
//                          the answer and the distinct minima
//   uncertainty.cc         the answer's covariance, estimates, correlations, combinations
//   profile.cc             profile-likelihood intervals
// Internal: not installed, not part of recap/estimation/estimator.h.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "recap/estimation/estimator.h"

namespace recap::estimation::internal {

// ---- estimation_options.cc ----

// log m, log I, mu, log K, log C: every parameter but friction is fitted as its logarithm.
bool IsLogParameter(Parameter p);
double& Ref(PhysicalParams& params, Parameter p);
bool IsEstimated(const EstimationOptions& options, Parameter p);
std::string JoinNames(const std::vector<Parameter>& ps);  // "mass, inertia and friction"
// Bad options are input errors (std::invalid_argument), named with the value and the range.
void ValidateOptions(const EstimationOptions& o);

// body(0..n-1) on up to `threads` threads; each index is independent, so the results do not
// depend on the thread count. The first exception is rethrown.
void ParallelFor(int n, int threads, const std::function<void(int)>& body);

// ---- impact_windows.cc ----

// Gap r_t + r_e - |p_t - p_e| of the closer arm at sample i, from the observations alone.
double ObservedGap(const ObservationSample& s, double r_t, const std::array<double, kArms>& r_e);

// Runs [first, last] of samples whose observed gap exceeds -margin and that reach contact
// (gap > 0 somewhere): the impacts as the log shows them.
std::vector<std::pair<int, int>> ContactRuns(const ObservationLog& log, double r_t,
                                             const std::array<double, kArms>& r_e,
                                             double margin);

// The log with each target pose coordinate replaced by the median of the 5 samples around
// it: for the starting guesses and the impact windows only, so that a gross motion-capture
// outlier (a swapped marker) can neither fake a contact nor spoil a line fit or the
// impulse-momentum mass guess. The fit itself sees the raw poses through the robust loss.
ObservationLog MedianFiltered(const ObservationLog& log);

// What the windows are cut from: the raw log (the poses the fit sees), its median-filtered
// copy (windows, gaps and start guesses), the tips' tracks and the near-contact margin.
struct LogView {
  LogView(const ObservationLog& raw, double margin);
  const ObservationLog& log;
  const ObservationLog filtered;
  const std::array<TipTrack, kArms> tracks;
  const double margin;
};

// The windows of one tiling of the log (one max_window): spans, model data, guessed states.
struct Tiling {
  double max_window = 0.0;
  std::vector<WindowSpan> spans;
  std::vector<WindowData> windows;
  std::vector<std::array<double, 6>> guessed_states;
  std::vector<ImpactWindow> info;
  bool linked = false;
};

// The tiling for the window length bound `max_window` (options' other window settings).
std::unique_ptr<Tiling> MakeTiling(const LogView& view, const WindowConstants& c,
                                   const EstimationOptions& options, double max_window);

// The default start: options.initial where given, else the impulse-momentum mass,
// I = m r_t^2 / 2, mu = 0.3 and K, C at their held values (else 1000 N/m, 10 N s/m).
PhysicalParams DefaultStart(const LogView& view, const WindowConstants& c,
                            const EstimationOptions& options, const PhysicalParams& held);

// The designed starts: the default, then up to options.starts - 1 points of a half
// fraction 2^(3-1) of two levels of mass, inertia (as a fraction of m r_t^2) and friction.
std::vector<PhysicalParams> DesignedStarts(const PhysicalParams& start, const WindowConstants& c,
                                           const EstimationOptions& options,
                                           const PhysicalParams& held);

// ---- window_fit.cc ----

// One fit's unknowns (the Ceres problem's parameter blocks point into them) and where its
// last solve stopped.
struct Fit {
  const Tiling* tiling = nullptr;
  std::array<double, kNumParameters> theta{};
  std::vector<std::array<double, 6>> states;
  ceres::Solver::Summary summary;
  int iterations = 0;
  double initial_cost = NAN;
  bool converged = false;
};

// A stretch of residuals that is not noise: [from, to] s, |mean| z in sds.
struct SystematicResidual {
  double from = 0.0, to = 0.0, z = 0.0;
};

// The fit of one tiling: which parameters are free, the values of the held ones and the
// solver's settings. Const and stateless, so fits run on several threads at once.
class WindowFitter {
 public:
  WindowFitter(const EstimationOptions& options, const PhysicalParams& held);

  // The unknowns at `from` (held parameters at their held values), states guessed.
  Fit MakeFit(const PhysicalParams& from, const Tiling* tiling) const;
  // Internal coordinates -> the estimated parameters (others NAN).
  PhysicalParams Physical(const std::array<double, kNumParameters>& theta) const;
  // One residual block per window; linked: with the continuity defect to the next window's
  // state (LinkedWindowCost), else the poses alone.
  std::unique_ptr<ceres::Problem> Build(const WindowConstants& wc, bool linked, Fit& f) const;
  // One Levenberg-Marquardt solve; counts the iterations into f.
  void Solve(ceres::Problem* problem, Fit& f) const;
  // The staged solves from a start (window states alone, then unlinked, then linked).
  void FitFromStart(const WindowConstants& wc, Fit& f, bool final_solve) const;
  const ceres::Solver::Options& solver_options() const { return solver_; }

 private:
  std::array<double, kNumParameters> ToTheta(const PhysicalParams& from) const;

  const EstimationOptions& options_;
  PhysicalParams held_;
  ceres::Solver::Options solver_;
};

// The pose residuals of every window (sigma units, without the robust loss).
std::vector<PoseResidual> PoseResiduals(const WindowConstants& wc, const Fit& f);
// Half windows whose mean pose residual is not noise (|z| > 4.5).
std::vector<SystematicResidual> SystematicResiduals(const WindowConstants& wc, const Fit& f);

// ---- multistart.cc ----

// Every start fitted: the tilings (the first from options.max_window, then any retried
// window lengths), the starts, their fits and the answer among them.
struct Multistart {
  std::vector<std::unique_ptr<Tiling>> tilings;
  std::vector<PhysicalParams> start_points;  // one per fit
  std::vector<Fit> fits;
  int best = -1;                             // the answer: the lowest converged fit
  std::vector<SystematicResidual> misfit;    // the answer's systematic residuals
  WindowConstants constants;                 // c with the measured sigmas, no robust loss
  WindowConstants fit_constants;             // the final solves' constants (options' loss)
};

// Fits every start on `first` (when measure_sigmas, the default start first, alone, to
// measure the sigmas from its residuals), then, when the answer's residuals are not noise
// or nothing converged, refits the default start on other window lengths.
Multistart FitStarts(const WindowFitter& fitter, const LogView& view,
                     const EstimationOptions& options, std::unique_ptr<Tiling> first,
                     std::vector<PhysicalParams> start_points, const WindowConstants& c,
                     bool measure_sigmas, int threads);

// The starts' records and the distinct minima the converged ones reached, lowest first,
// with a warning for each second minimum within kCloseMinimumChi2.
struct StartsAndMinima {
  std::vector<StartRecord> starts;
  std::vector<LocalMinimum> minima;
  std::vector<std::string> warnings;
};
StartsAndMinima DistinctMinima(const Multistart& ms, const WindowFitter& fitter,
                               const EstimationOptions& options, const Eigen::MatrixXd& cov,
                               bool have_covariance);

// ---- uncertainty.cc ----

// The covariance of the estimated parameters (internal coordinates, options.estimate order)
// at the answer, and the parameters a rank-deficient Jacobian cannot separate.
struct ParameterCovariance {
  Eigen::MatrixXd cov;
  bool have = false;
  std::vector<Parameter> degenerate;
  std::vector<std::string> notes;
};
ParameterCovariance AnswerCovariance(ceres::Problem* problem, Fit& answer,
                                     const EstimationOptions& options);

// The estimates in physical units (delta method), each identifiable or with its reason;
// notes on the ones not identifiable.
std::vector<ParameterEstimate> ParameterEstimates(const Fit& answer,
                                                  const ParameterCovariance& covariance,
                                                  const EstimationOptions& options,
                                                  const PhysicalParams& truth, bool converged,
                                                  std::vector<std::string>& notes);
Eigen::MatrixXd Correlation(const std::vector<ParameterEstimate>& parameters,
                            const ParameterCovariance& covariance);
// Correlations beyond 0.95: the log determines a ratio (or product) better than its parts.
std::vector<DeterminedCombination> DeterminedCombinations(
    const std::vector<ParameterEstimate>& parameters, const Eigen::MatrixXd& correlation);

// ---- profile.cc ----

// Sets each identifiable parameter's profile-likelihood 95 % interval (when options.profile)
// and returns the warnings: a lower chi-square found, an interval not completed or one that
// disagrees with the covariance's.
std::vector<std::string> ProfileIntervals(const WindowFitter& fitter, const WindowConstants& fc,
                                          const Fit& answer, double best_cost,
                                          const Eigen::MatrixXd& cov, bool run,
                                          const EstimationOptions& options, int threads,
                                          std::vector<ParameterEstimate>& parameters);

}  // namespace recap::estimation::internal
