#include "motion/body_pose.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace mps {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Time since the motion started, held at stop; whether it is moving at t.
double motion_time(const MotionSpec& m, double t) {
  return std::clamp(t, m.start, std::max(m.start, m.stop)) - m.start;
}
bool is_moving(const MotionSpec& m, double t) {
  return t > m.start && t < m.stop;
}

// A raw signal s(tau) and its rate, before the ramp, relative to tau = 0.
struct Signal {
  Vec3d d = {0, 0, 0};
  double angle = 0;
  Vec3d rate = {0, 0, 0};
  double angular_rate = 0;
};

Signal sine_signal(const MotionSpec& m, double tau) {
  const double w = 2 * kPi * m.frequency;
  const double s = std::sin(w * tau + m.phase) - std::sin(m.phase);
  const double c = w * std::cos(w * tau + m.phase);
  Signal out;
  for (int k = 0; k < 3; ++k) {
    out.d[k] = m.amplitude[k] * s;
    out.rate[k] = m.amplitude[k] * c;
  }
  out.angle = m.rotation_amplitude * s;
  out.angular_rate = m.rotation_amplitude * c;
  return out;
}

// Linear interpolation in the table, held at its ends; the segment's slope as the rate.
Signal table_sample(const MotionSpec& m, double tau) {
  const std::vector<double>& t = m.table_time;
  Signal out;
  if (tau <= t.front() || tau >= t.back()) {
    const std::size_t k = tau <= t.front() ? 0 : t.size() - 1;
    out.d = m.table_displacement[k];
    out.angle = m.table_angle[k];
    return out;
  }
  const std::size_t hi = std::size_t(std::upper_bound(t.begin(), t.end(), tau) - t.begin());
  const std::size_t lo = hi - 1;
  const double span = t[hi] - t[lo], f = (tau - t[lo]) / span;
  for (int k = 0; k < 3; ++k) {
    const double a = m.table_displacement[lo][k], b = m.table_displacement[hi][k];
    out.d[k] = a + f * (b - a);
    out.rate[k] = (b - a) / span;
  }
  out.angle = m.table_angle[lo] + f * (m.table_angle[hi] - m.table_angle[lo]);
  out.angular_rate = (m.table_angle[hi] - m.table_angle[lo]) / span;
  return out;
}

Signal table_signal(const MotionSpec& m, double tau) {
  Signal s = table_sample(m, tau);
  const Signal zero = table_sample(m, 0.0);
  for (int k = 0; k < 3; ++k) s.d[k] -= zero.d[k];
  s.angle -= zero.angle;
  return s;
}

// R(axis, a) - I by Rodrigues' formula: sin a K + (1 - cos a) K^2, K the cross matrix.
template <class T>
void rotation_minus_identity(const Vec3d& n, double a, T out[9]) {
  const double K[9] = {0, -n[2], n[1], n[2], 0, -n[0], -n[1], n[0], 0};
  const double s = std::sin(a), c1 = 1 - std::cos(a);
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) {
      double k2 = 0;
      for (int j = 0; j < 3; ++j) k2 += K[3 * r + j] * K[3 * j + col];
      out[3 * r + col] = T(s * K[3 * r + col] + c1 * k2);
    }
}

Vec3 to_real(const Vec3d& v) {
  return {real(v[0]), real(v[1]), real(v[2])};
}

}  // namespace

BodyPose pose_at(const MotionSpec& m, double t) {
  const double tau = motion_time(m, t);
  const Signal s = m.kind == MotionSpec::Kind::kSine ? sine_signal(m, tau) : table_signal(m, tau);
  double ramp = 1, ramp_rate = 0;
  if (tau < m.ramp) {
    ramp = 0.5 * (1 - std::cos(kPi * tau / m.ramp));
    ramp_rate = 0.5 * kPi / m.ramp * std::sin(kPi * tau / m.ramp);
  }
  const bool moving = is_moving(m, t);
  BodyPose pose;
  for (int k = 0; k < 3; ++k) {
    pose.shift[k] = ramp * s.d[k];
    pose.velocity[k] = moving ? ramp_rate * s.d[k] + ramp * s.rate[k] : 0.0;
  }
  pose.angle = ramp * s.angle;
  pose.angular_rate = moving ? ramp_rate * s.angle + ramp * s.angular_rate : 0.0;
  return pose;
}

RigidSteps rigid_steps(const std::vector<MotionSpec>& motions, double t0, double t1) {
  if (motions.size() > std::size_t(RigidSteps::kMaxBodies))
    throw std::invalid_argument("more moving solids than RigidSteps holds");
  RigidSteps steps;
  for (const MotionSpec& m : motions) {
    const BodyPose a = pose_at(m, t0), b = pose_at(m, t1);
    RigidStep& s = steps.body[steps.count++];
    s.body = m.body;
    Vec3d pivot_old{}, pivot_new{}, omega{}, accel{}, alpha{};
    const double rate = t1 > t0 ? 1 / (t1 - t0) : 0.0;
    for (int k = 0; k < 3; ++k) {
      pivot_old[k] = m.centre[k] + a.shift[k];
      pivot_new[k] = m.centre[k] + b.shift[k];
      omega[k] = b.angular_rate * m.axis[k];
      accel[k] = (b.velocity[k] - a.velocity[k]) * rate;
      alpha[k] = (b.angular_rate - a.angular_rate) * m.axis[k] * rate;
    }
    s.shift = to_real({b.shift[0] - a.shift[0], b.shift[1] - a.shift[1], b.shift[2] - a.shift[2]});
    rotation_minus_identity(m.axis, b.angle - a.angle, s.turn);
    s.pivot_old = to_real(pivot_old);
    s.pivot_new = to_real(pivot_new);
    s.velocity = to_real(b.velocity);
    s.omega = to_real(omega);
    s.acceleration = to_real(accel);
    s.angular_acceleration = to_real(alpha);
  }
  return steps;
}

double max_solid_speed(const PhysicsParams& params, double t) {
  double fastest = 0;
  for (const MotionSpec& m : params.motions) {
    const BodyPose pose = pose_at(m, t);
    double reach2 = 0;  // farthest domain corner from the moving pivot
    for (int corner = 0; corner < 8; ++corner) {
      double r2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double x = (corner >> k) & 1 ? params.domain_max[k] : params.domain_min[k];
        const double d = x - (m.centre[k] + pose.shift[k]);
        r2 += d * d;
      }
      reach2 = std::max(reach2, r2);
    }
    const double v = std::hypot(pose.velocity[0], pose.velocity[1], pose.velocity[2]);
    fastest = std::max(fastest, v + std::fabs(pose.angular_rate) * std::sqrt(reach2));
  }
  return fastest;
}

Vec3d moved_point(const MotionSpec& m, const BodyPose& pose, const Vec3d& x) {
  double turn[9];
  rotation_minus_identity(m.axis, pose.angle, turn);
  Vec3d out{};
  for (int r = 0; r < 3; ++r) {
    double rotated = 0;
    for (int k = 0; k < 3; ++k) rotated += turn[3 * r + k] * (x[k] - m.centre[k]);
    out[r] = x[r] + pose.shift[r] + rotated;
  }
  return out;
}

}  // namespace mps
