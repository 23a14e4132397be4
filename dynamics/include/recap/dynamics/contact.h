// Contact between a spherical tip and the disc target (MODEL.md Section 4), for any
// scalar type, so that estimation can differentiate the force with respect to the
// target's mass, inertia, friction and the contact's stiffness and damping.
//
//   d = p_t - p_e, n = d/|d| (tip centre -> target centre), t = z x n
//   delta = r_t + r_e - |d|, P = p_t - r_t n (on the target's surface)
//   v_rel = (v_t + w_t x (P - p_t)) - (v_e + w_e x (P - p_e))   (target point minus tip point)
//   delta_dot = -v_rel . n, v_s = v_rel . t
//   f_n = max(0, K delta + C delta_dot)       or  K delta^p max(0, 1 + d delta_dot)
//         (with damping_onset_time tau > 0: delta_dot -> min(delta_dot, delta / tau) while
//         delta_dot > 0, a continuous onset for fixed-step integrators)
//   f_t = -mu f_n v_s / sqrt(v_s^2 + eps^2)
//   F_P = f_n n + f_t t acts on the target at P; -F_P acts on the tip's link at P.
//
// `active` is the event-determined contact state: while it is true the force law is
// evaluated even if delta has rounded to a small negative value just after onset
// (MODEL.md 4, [spec]); while it is false there is no force whatever delta is.
#pragma once

#include <cmath>
#include <type_traits>

#include "recap/dynamics/kinematics.h"

namespace recap::dynamics {

template <typename S>
struct ContactKinematics {
  S penetration;       // delta
  S penetration_rate;  // delta_dot
  S slip_velocity;     // v_s
  Vec2<S> normal;      // n
  Vec2<S> tangent;     // t
  Vec2<S> point;       // P
};

template <typename S>
struct ContactForce {
  ContactKinematics<S> kin;
  S normal_force = S(0);    // f_n >= 0
  S friction_force = S(0);  // f_t
  S elastic_force = S(0);   // the conservative part of f_n: K delta or K delta^p
  Vec2<S> force = Vec2<S>::Zero();  // F_P on the target
  S target_torque = S(0);           // (P - p_t) x F_P
  bool active = false;
};

// Geometry and relative velocity; defined whenever the centres do not coincide. The radii
// and the tip's motion may be of a plainer scalar E than the target's S (the estimator's tips
// are logged doubles, its target Jets: Jet-double arithmetic skips the zero derivatives).
template <typename S, typename E = S>
ContactKinematics<S> ComputeContactKinematics(const E& target_radius, const E& tip_radius,
                                              const Vec2<S>& p_t, const Vec2<S>& v_t,
                                              const S& omega_t,
                                              const Vec2<std::type_identity_t<E>>& p_e,
                                              const Vec2<std::type_identity_t<E>>& v_e,
                                              const std::type_identity_t<E>& omega_e) {
  using std::sqrt;
  ContactKinematics<S> c;
  const Vec2<S> d = p_t - p_e;
  const S distance = sqrt(d.squaredNorm());
  c.normal = d / distance;
  c.tangent = Perp(c.normal);
  c.penetration = target_radius + tip_radius - distance;
  c.point = p_t - target_radius * c.normal;
  const Vec2<S> v_rel = (v_t + omega_t * Perp(Vec2<S>(c.point - p_t))) -
                        (v_e + omega_e * Perp(Vec2<S>(c.point - p_e)));
  c.penetration_rate = -v_rel.dot(c.normal);
  c.slip_velocity = v_rel.dot(c.tangent);
  return c;
}

// The double-valued parameters of a Model as another scalar type.
template <typename S>
ContactParams<S> CastContactParams(const Contact& c) {
  ContactParams<S> p;
  p.law = c.law;
  p.stiffness = S(c.stiffness);
  p.damping = S(c.damping);
  p.friction = S(c.friction);
  p.regularization = S(c.regularization);
  p.exponent = S(c.exponent);
  p.hc_damping = S(c.hc_damping);
  p.damping_onset_time = c.damping_onset_time;
  return p;
}

template <typename S>
S SmoothSign(const S& v, const S& eps) {
  using std::sqrt;
  return v / sqrt(v * v + eps * eps);
}

template <typename S, typename E = S>
ContactForce<S> ComputeContactForce(const ContactParams<S>& params, const E& target_radius,
                                    const E& tip_radius, const Vec2<S>& p_t, const Vec2<S>& v_t,
                                    const S& omega_t, const Vec2<std::type_identity_t<E>>& p_e,
                                    const Vec2<std::type_identity_t<E>>& v_e,
                                    const std::type_identity_t<E>& omega_e, bool active) {
  using std::pow;
  ContactForce<S> f;
  f.kin = ComputeContactKinematics<S, E>(target_radius, tip_radius, p_t, v_t, omega_t, p_e, v_e,
                                         omega_e);
  f.active = active;
  if (!active) return f;
  const S& delta = f.kin.penetration;
  const S& delta_dot = f.kin.penetration_rate;
  if (params.law == NormalLaw::kSpringDamper) {
    f.elastic_force = params.stiffness * delta;
    S rate = delta_dot;
    if (params.damping_onset_time > 0.0 && delta_dot > S(0) &&
        delta < delta_dot * params.damping_onset_time) {
      rate = delta / params.damping_onset_time;  // the damper engaging, continuous from 0
    }
    const S fn = f.elastic_force + params.damping * rate;
    f.normal_force = fn > S(0) ? fn : S(0);
  } else {
    if (delta > S(0)) {
      f.elastic_force = params.stiffness * pow(delta, params.exponent);
      const S factor = S(1) + params.hc_damping * delta_dot;
      f.normal_force = factor > S(0) ? S(f.elastic_force * factor) : S(0);
    }
  }
  f.friction_force =
      -params.friction * f.normal_force * SmoothSign(f.kin.slip_velocity, params.regularization);
  f.force = f.normal_force * f.kin.normal + f.friction_force * f.kin.tangent;
  f.target_torque = Cross(Vec2<S>(f.kin.point - p_t), f.force);
  return f;
}

// Elastic energy stored in an active contact: K delta^2 / 2 or K delta^(p+1) / (p+1).
template <typename S>
S ContactPotential(const ContactParams<S>& params, const ContactForce<S>& f) {
  using std::pow;
  if (!f.active) return S(0);
  const S& delta = f.kin.penetration;
  if (params.law == NormalLaw::kSpringDamper) return S(0.5) * params.stiffness * delta * delta;
  if (delta <= S(0)) return S(0);
  return params.stiffness * pow(delta, params.exponent + S(1)) / (params.exponent + S(1));
}

// Power dissipated by a contact (>= 0): (f_n - f_elastic) delta_dot - f_t v_s. With the
// spring-damper law this is MODEL.md 6's integrand, which also counts the spring energy
// lost while the clamp holds f_n at zero.
template <typename S>
S ContactDissipation(const ContactForce<S>& f) {
  if (!f.active) return S(0);
  return (f.normal_force - f.elastic_force) * f.kin.penetration_rate -
         f.friction_force * f.kin.slip_velocity;
}

}  // namespace recap::dynamics
