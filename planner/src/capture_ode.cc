#include "capture_ode.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace recap::planner::internal {

using dynamics::kNumArms;

struct CaptureOde::JetScratch {
  JetScratch(const dynamics::Robot& robot, int full_size, int size)
      : ws(robot, full_size), y(size), ydot(size) {}
  OdeWorkspace<Jet> ws;
  std::vector<Jet> y, ydot;
};

CaptureOde::CaptureOde(const Scenario& s, const CaptureController& controller,
                       Formulation formulation, const DiscreteState& discrete)
    : reduced_(formulation == Formulation::kMomentum),
      scenario_(s),
      model_(s.model),
      layout_(s.model.robot),
      controller_(controller),
      discrete_(discrete),
      w_(s.model.robot, layout_.size + kNumQuadratures),
      packed_(Eigen::VectorXd::Zero(Size())),
      quadrature_ws_(s.model.robot, layout_.size + kNumQuadratures),
      integrands_y_(Eigen::VectorXd::Zero(Size() - kNumQuadratures)),
      integrands_discrete_(s.model.robot.NumJoints()),
      observation_y_(Eigen::VectorXd::Zero(Size() - kNumQuadratures)),
      observation_discrete_(s.model.robot.NumJoints()),
      expansion_y_(Eigen::VectorXd::Zero(Size() - kNumQuadratures)),
      events_robot_(s.model.robot),
      jets_(std::make_unique<JetScratch>(s.model.robot, FullSize(), Size())) {}

CaptureOde::~CaptureOde() = default;

template <typename S>
void CaptureOde::Expand(std::span<const S> y, VecX<S>& x, dynamics::RobotData<S>& rd) const {
  x.resize(FullSize());
  const Eigen::Map<const VecX<S>> yv(y.data(), static_cast<Eigen::Index>(y.size()));
  if (!reduced_) {
    x = yv;
    return;
  }
  const int dof = layout_.dof, b = dynamics::kBaseDof, n = layout_.joints;
  // Plain copies: Eigen's segment assignments of run-time sizes cost three times as much.
  const int rest = FullSize() - layout_.target_position;
  S* xp = x.data();
  std::copy_n(y.data(), dof, xp + layout_.q);
  std::copy_n(y.data() + dof, n, xp + layout_.qd + b);
  std::copy_n(y.data() + dof + n, rest, xp + layout_.target_position);
  std::fill_n(xp + layout_.qd, b, S(0));
  // Positions only: every caller's next step is UpdateVelocities with the base velocity
  // found here (EvaluateContacts with positions_ready), which writes all the velocities.
  dynamics::ForwardPositions(model_.robot, x.segment(layout_.q, dof), rd);
  dynamics::ComputeMassMatrix(model_.robot, rd, /*with_bias=*/false);
  const dynamics::Vec2<S> p_t = x.template segment<2>(layout_.target_position);
  const dynamics::Vec2<S> v_t = x.template segment<2>(layout_.target_velocity);
  const double mt = model_.target.mass;
  const dynamics::Vec2<S> p_c = linear_momentum_.template cast<S>() - mt * v_t;
  const S l_c = angular_momentum_ - (mt * dynamics::Cross<S>(p_t, v_t) +
                                     model_.target.inertia * x(layout_.target_rate));
  const dynamics::Vec2<S> r0 = x.template segment<2>(layout_.q);
  const Eigen::Matrix<S, 3, 1> l_b(p_c.x(), p_c.y(), l_c - dynamics::Cross<S>(r0, p_c));
  // H_b v_b = l_b - H_bm phi_dot in plain loops and a fixed-size 3 x 3 L D L^T: Eigen's
  // product of the 3 x n block calls its general kernel, and the two together cost more
  // than the rest of this function (ten thousand times a run).
  const auto& H = rd.mass_matrix;
  Eigen::Matrix<S, 3, 1> v = l_b;
  for (int j = 0; j < n; ++j) {
    const S rate = x(layout_.qd + b + j);
    for (int i = 0; i < 3; ++i) v(i) -= H(i, b + j) * rate;
  }
  Eigen::Matrix<S, 3, 3> l = H.template topLeftCorner<3, 3>();
  Eigen::Matrix<S, 3, 1> inverse_diagonal;
  dynamics::LdltInPlace(l, inverse_diagonal);
  dynamics::LdltSolveInPlace(l, inverse_diagonal, v);
  x.segment(layout_.qd, b) = v;
}

template <typename S>
void CaptureOde::Compress(const VecX<S>& x, std::span<S> y) const {
  Eigen::Map<VecX<S>> yv(y.data(), static_cast<Eigen::Index>(y.size()));
  if (!reduced_) {
    yv = x;
    return;
  }
  const int dof = layout_.dof, b = dynamics::kBaseDof, n = layout_.joints;
  const int rest = FullSize() - layout_.target_position;
  const S* xp = x.data();
  std::copy_n(xp + layout_.q, dof, y.data());
  std::copy_n(xp + layout_.qd + b, n, y.data() + dof);
  std::copy_n(xp + layout_.target_position, rest, y.data() + dof + n);
}

template <typename S>
void CaptureOde::Evaluate(const VecX<S>& x, OdeWorkspace<S>& ws, bool mass_matrix_ready) const {
  const auto xv = x.head(layout_.size);
  auto& data = ws.data;
  ws.xdot.resize(FullSize());
  dynamics::EvaluateSystem(model_, discrete_.force_active, xv, data, mass_matrix_ready);
  if (discrete_.continuous) {
    const BasicControllerInput<S> in{&data.robot, data.target_position, data.target_velocity};
    controller_.JointRatesOf(discrete_.controller, in, ws.controller, ws.rates);
  } else {
    ws.rates = discrete_.held_rates.template cast<S>();
  }
  const int n = layout_.joints;
  controller_.ServoTorquesOf(xv.segment(layout_.phi_ref, n), xv.segment(layout_.q + 3, n),
                             xv.segment(layout_.qd + 3, n), ws.rates, ws.tau);
  dynamics::ComputeStateDerivative(model_, ws.tau, ws.rates, data, ws.xdot.head(layout_.size));
  S* quad = ws.xdot.data() + layout_.size;
  quad[0] = S(0.0);
  quad[1] = dynamics::ActuatorPower(model_.robot, data.robot, ws.tau);
  for (int k = 0; k < kNumArms; ++k) {
    quad[0] += dynamics::ContactDissipation(data.contact[k]);
    quad[kImpulse0 + 2 * k] = data.contact[k].normal_force;
    quad[kImpulse0 + 1 + 2 * k] = data.contact[k].friction_force;
  }
}

void CaptureOde::Evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& xdot) {
  observation_valid_ = false;
  expansion_valid_ = false;
  Evaluate<double>(x, w_, /*mass_matrix_ready=*/false);
  xdot = w_.xdot;
}

template <typename S>
int CaptureOde::EvaluateReduced(std::span<const S> y, std::span<S> ydot,
                                OdeWorkspace<S>& ws) const {
  Expand<S>(y, ws.x, ws.data.robot);
  Evaluate<S>(ws.x, ws, /*mass_matrix_ready=*/reduced_);
  Compress<S>(ws.xdot, ydot);
  return 0;
}

int CaptureOde::Rhs(double /*t*/, std::span<const double> y, std::span<double> ydot) {
  observation_valid_ = false;
  expansion_valid_ = false;
  EvaluateReduced<double>(y, ydot, w_);
  for (double v : ydot) {
    if (!std::isfinite(v)) return 1;  // a trial state the solution should not visit
  }
  return 0;
}

void CaptureOde::EvaluateIntegrands(std::span<const double> y, OdeWorkspace<double>& ws) const {
  Expand<double>(y, ws.x, ws.data.robot);
  EvaluateIntegrandsOfExpanded(ws);
}

void CaptureOde::EvaluateIntegrandsOfExpanded(OdeWorkspace<double>& ws) const {
  const auto xv = ws.x.head(layout_.size);
  auto& data = ws.data;
  // Expand put the kinematics at these positions into data in the momentum formulation.
  dynamics::EvaluateContacts(model_, discrete_.force_active, xv, data,
                             /*positions_ready=*/reduced_);
  // The controller needs H: Expand computed it in the momentum formulation.
  if (!reduced_) dynamics::ComputeMassMatrix(model_.robot, data.robot);
  if (discrete_.continuous) {
    const ControllerInput in{&data.robot, data.target_position, data.target_velocity};
    controller_.JointRatesOf(discrete_.controller, in, ws.controller, ws.rates);
  } else {
    ws.rates = discrete_.held_rates;
  }
  const int n = layout_.joints;
  controller_.ServoTorquesOf(xv.segment(layout_.phi_ref, n), xv.segment(layout_.q + 3, n),
                             xv.segment(layout_.qd + 3, n), ws.rates, ws.tau);
}

namespace {

// Whether the right-hand side under `now` is the one under `then` (a snapshot Keep made).
bool SameDiscreteState(const DiscreteState& now, const DiscreteState& then) {
  const ControllerState& a = now.controller;
  const ControllerState& b = then.controller;
  return now.force_active == then.force_active && now.continuous == then.continuous &&
         a.phase == b.phase && a.tracking_arm == b.tracking_arm &&
         a.in_contact == b.in_contact && a.predict_path == b.predict_path &&
         a.first_contact_seen == b.first_contact_seen &&
         (now.continuous || now.held_rates == then.held_rates);
}

// Copies what SameDiscreteState compares (assigning held_rates allocates nothing: its size
// is set at construction).
void Keep(const DiscreteState& now, DiscreteState& snapshot) {
  snapshot.force_active = now.force_active;
  snapshot.controller = now.controller;
  snapshot.continuous = now.continuous;
  if (!now.continuous) snapshot.held_rates = now.held_rates;
}

// Whether y (the quadratures aside: the first kept.size() components) is kept, bit for bit
// (memcmp: a tenth of an element-wise == loop's instructions; a -0.0 for a 0.0 only costs
// an evaluation, and the same NaN gives the same evaluation).
bool SamePoint(std::span<const double> y, const Eigen::VectorXd& kept) {
  const std::size_t bytes = sizeof(double) * static_cast<std::size_t>(kept.size());
  return std::memcmp(kept.data(), y.data(), bytes) == 0;
}

}  // namespace

bool CaptureOde::SameDiscreteStateAsIntegrands() const {
  return SameDiscreteState(discrete_, integrands_discrete_);
}

int CaptureOde::QuadratureRhs(double /*t*/, std::span<const double> y, std::span<double> ydot) {
  OdeWorkspace<double>& ws = quadrature_ws_;
  EvaluateIntegrands(y, ws);
  const int m = Size() - kNumQuadratures;
  double* quad = ydot.data() + m;
  quad[0] = 0.0;
  quad[1] = dynamics::ActuatorPower(model_.robot, ws.data.robot, ws.tau);
  for (int k = 0; k < kNumArms; ++k) {
    quad[0] += dynamics::ContactDissipation(ws.data.contact[k]);
    quad[kImpulse0 + 2 * k] = ws.data.contact[k].normal_force;
    quad[kImpulse0 + 1 + 2 * k] = ws.data.contact[k].friction_force;
  }
  std::copy(y.begin(), y.begin() + m, integrands_y_.data());
  Keep(discrete_, integrands_discrete_);
  integrands_valid_ = true;
  for (int j = 0; j < kNumQuadratures; ++j) {
    if (!std::isfinite(quad[j])) return 1;  // a trial state the solution should not visit
  }
  return 0;
}

void CaptureOde::EvaluateForPeaks(std::span<const double> y) {
  if (IntegrandsAt(y) && SameDiscreteStateAsIntegrands()) {
    w_.data.contact = quadrature_ws_.data.contact;
    w_.tau = quadrature_ws_.tau;
    ++peak_reuses_;
    observation_valid_ = false;  // the rest of w_ is another point's
    return;
  }
  EvaluateIntegrandsForObservation(y);
}

void CaptureOde::EvaluateObservation(std::span<const double> y) {
  if (observation_valid_ && SamePoint(y, observation_y_) &&
      SameDiscreteState(discrete_, observation_discrete_)) {
    ++observation_reuses_;
    return;
  }
  EvaluateIntegrandsForObservation(y);
}

const Eigen::VectorXd& CaptureOde::ExpandPoint(std::span<const double> y) {
  if (!(expansion_valid_ && SamePoint(y, expansion_y_))) {
    observation_valid_ = false;
    Expand<double>(y, w_.x, w_.data.robot);
    std::copy(y.begin(), y.begin() + expansion_y_.size(), expansion_y_.data());
    expansion_valid_ = true;
  } else {
    ++expansion_reuses_;
    // Kept from an evaluation at this point whose quadratures were not read (the step
    // observer's): the expansion's are y's.
    std::copy(y.end() - kNumQuadratures, y.end(), w_.x.data() + QuadratureIndex());
  }
  return w_.x;
}

void CaptureOde::EvaluateIntegrandsForObservation(std::span<const double> y) {
  ExpandPoint(y);  // kept from Run::State() at this point, or expanded now
  EvaluateIntegrandsOfExpanded(w_);
  std::copy(y.begin(), y.begin() + observation_y_.size(), observation_y_.data());
  Keep(discrete_, observation_discrete_);
  observation_valid_ = true;
}

std::vector<integrators::OdeSystem::KinematicPair> CaptureOde::KinematicPairs() const {
  const dynamics::StateLayout& L = layout_;
  const int b = dynamics::kBaseDof;
  // The index in y of the full state's component k (Expand: y drops the base velocity).
  auto in_y = [&](int k) { return !reduced_ || k < L.qd ? k : k - b; };
  std::vector<KinematicPair> pairs;
  for (int k = reduced_ ? b : 0; k < L.dof; ++k) pairs.emplace_back(in_y(L.q + k), in_y(L.qd + k));
  for (int k = 0; k < 2; ++k)
    pairs.emplace_back(in_y(L.target_position + k), in_y(L.target_velocity + k));
  pairs.emplace_back(in_y(L.target_angle), in_y(L.target_rate));
  return pairs;
}

int CaptureOde::Jacobian(double /*t*/, std::span<const double> y, Eigen::Ref<Eigen::MatrixXd> J) {
  // Forward mode in passes of kJetWidth directions over the columns that can be non-zero
  // (the quadratures' columns are zero: nothing depends on them).
  // J is Size() x Size(), or without the quadratures' rows and columns (CVODE).
  const int n = Size();
  const int rows = static_cast<int>(J.rows());
  const int columns = n - kNumQuadratures;
  JetScratch& js = *jets_;
  for (int i = 0; i < n; ++i) js.y[i] = Jet(y[i]);
  for (int first = 0; first < columns; first += kJetWidth) {
    const int width = std::min(kJetWidth, columns - first);
    for (int c = 0; c < width; ++c) js.y[first + c].v[c] = 1.0;
    EvaluateReduced<Jet>(std::span<const Jet>(js.y.data(), js.y.size()),
                         std::span<Jet>(js.ydot.data(), js.ydot.size()), js.ws);
    for (int c = 0; c < width; ++c) js.y[first + c].v[c] = 0.0;
    for (int r = 0; r < rows; ++r) {
      const Jet& d = js.ydot[r];
      for (int c = 0; c < width; ++c) J(r, first + c) = d.v[c];
    }
  }
  for (int c = 0; c < columns; ++c) {
    if (!J.col(c).allFinite()) return 1;  // a trial state the solution should not visit
  }
  return 0;
}

bool CaptureOde::IntegrandsAt(std::span<const double> y) const {
  return integrands_valid_ && SamePoint(y, integrands_y_);
}

void CaptureOde::Events(double t, std::span<const double> y, std::span<double> g) {
  // CVODE looks for roots at the end of each step, the point QuadratureRhs has just been
  // evaluated at: the kinematics there are the same numbers (they depend on y alone).
  if (IntegrandsAt(y)) {
    const dynamics::SystemData<double>& d = quadrature_ws_.data;
    EventsFrom(quadrature_ws_.x, d.robot.base_position, {d.contact[0].kin, d.contact[1].kin}, g);
    ++event_reuses_;
    return;
  }
  observation_valid_ = false;
  expansion_valid_ = false;
  Expand<double>(y, w_.x, w_.data.robot);
  FullEvents(t, w_.x, g);
}

void CaptureOde::FullEvents(double /*t*/, const Eigen::VectorXd& x, std::span<double> g) {
  const auto xv = x.head(layout_.size);
  dynamics::ForwardKinematics(model_.robot, xv.segment(layout_.q, layout_.dof),
                              xv.segment(layout_.qd, layout_.dof), events_robot_);
  const Eigen::Vector2d p_t = xv.segment<2>(layout_.target_position);
  const Eigen::Vector2d v_t = xv.segment<2>(layout_.target_velocity);
  const double w_t = xv(layout_.target_rate);
  std::array<dynamics::ContactKinematics<double>, kNumArms> contact;
  for (int k = 0; k < kNumArms; ++k) {
    const int last = model_.robot.NumLinks(k) - 1;
    contact[k] = dynamics::ComputeContactKinematics<double>(
        model_.target.radius, model_.robot.arms[k].tip_radius, p_t, v_t, w_t,
        events_robot_.tip_position[k], events_robot_.tip_velocity[k],
        events_robot_.link_rate[k][last]);
  }
  EventsFrom(x, events_robot_.base_position, contact, g);
}

void CaptureOde::EventsFrom(
    const Eigen::VectorXd& x, const Eigen::Vector2d& base_position,
    const std::array<dynamics::ContactKinematics<double>, kNumArms>& contact,
    std::span<double> g) const {
  const Eigen::Vector2d p_t = x.segment<2>(layout_.target_position);
  const Eigen::Vector2d v_t = x.segment<2>(layout_.target_velocity);
  const bool both = discrete_.force_active[0] && discrete_.force_active[1];
  const double v_tol2 = scenario_.capture.v_tol * scenario_.capture.v_tol;
  for (int k = 0; k < kNumArms; ++k) {
    const dynamics::ContactKinematics<double>& c = contact[k];
    g[kForceContact0 + k] = c.penetration;
    g[kControllerContact0 + k] = discrete_.controller.in_contact[k]
                                     ? c.penetration
                                     : c.penetration - controller_.params().delta_on;
    g[kApproachSpeed0 + k] = both ? v_tol2 - c.penetration_rate * c.penetration_rate : 1.0;
    g[kSlipSpeed0 + k] = both ? v_tol2 - c.slip_velocity * c.slip_velocity : 1.0;
  }
  const double r = scenario_.capture.escape_radius;
  g[kEscape] = r * r - (p_t - base_position).squaredNorm();
  const double v_min = controller_.params().v_min;
  g[kTargetSpeed] = discrete_.continuous && discrete_.controller.phase == Phase::kTrack
                        ? v_t.squaredNorm() - v_min * v_min
                        : 1.0;
}

// Used from other files: instantiated here, not left to the inliner's choice (a build with
// profile feedback inlined every use in this file and left the linker without them).
template void CaptureOde::Expand<double>(std::span<const double>, VecX<double>&,
                                         dynamics::RobotData<double>&) const;
template void CaptureOde::Compress<double>(const VecX<double>&, std::span<double>) const;

}  // namespace recap::planner::internal
