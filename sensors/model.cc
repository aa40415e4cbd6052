#include "sensors/model.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "sensors/error.h"
#include "sensors/measure.h"
#include "sensors/region.h"

namespace flashcov {

double LateralResolutionH(double fov_azimuth, int width_px, double depth) {
  return 2.0 * depth * std::tan(fov_azimuth / 2.0) / width_px;  // eq. 1
}

double LateralResolutionV(double fov_elevation, int height_px, double depth) {
  return 2.0 * depth * std::tan(fov_elevation / 2.0) / height_px;  // eq. 2
}

double DepthResolution(double pulse_width_s, double timer_resolution_s) {
  return kSpeedOfLight * std::max(pulse_width_s, timer_resolution_s) / 2.0;  // eq. 3
}

double MinimumRange(double z_w, double z_e, double z_b) {
  return std::max({z_w, z_e, z_b});
}

double ResolutionLimitedRange(double required_resolution, double fov, int pixels) {
  return required_resolution * pixels / (2.0 * std::tan(fov / 2.0));  // eq. 6, diagonal
}

double MaximumRange(double z_n, double z_h, double z_v) {
  return std::min({z_n, z_h, z_v});
}

DerivedRanges DeriveRanges(const SensorModel& m, const Application& app) {
  DerivedRanges d;
  d.R_c = DepthResolution(m.pulse_width_s, m.timer_resolution_s.value_or(m.pulse_width_s));
  d.z_e = d.R_c;
  d.z_min = MinimumRange(m.configuration_range, d.z_e, m.saturation_range);
  if (app.required_resolution) {
    d.z_h = ResolutionLimitedRange(*app.required_resolution, m.receiver_fov_azimuth, m.width_px);
    d.z_v = ResolutionLimitedRange(*app.required_resolution, m.receiver_fov_elevation, m.height_px);
  }
  d.z_max = MaximumRange(m.nominal_range, d.z_h, d.z_v);
  d.center = m.center.value_or(Vec3(0, 0, (d.z_min + d.z_max) / 2.0));  // eq. 19 default
  return d;
}

SensingRegion MakeSensingRegion(const SensorModel& m, const DerivedRanges& d) {
  SensingRegion r;
  r.tan_half_az = std::tan(m.receiver_fov_azimuth / 2.0);
  r.tan_half_el = std::tan(m.receiver_fov_elevation / 2.0);
  r.z_min = d.z_min;
  r.z_max = d.z_max;
  // eq. 13: |x| ≤ z tan(θ_d,a/2), |y| ≤ z tan(θ_d,e/2) as four half-spaces through the origin.
  r.normal[0] = Vec3(1, 0, -r.tan_half_az);
  r.normal[1] = Vec3(-1, 0, -r.tan_half_az);
  r.normal[2] = Vec3(0, 1, -r.tan_half_el);
  r.normal[3] = Vec3(0, -1, -r.tan_half_el);
  r.offset[0] = r.offset[1] = r.offset[2] = r.offset[3] = 0.0;
  // eq. 15-17: z_min ≤ z ≤ z_max.
  r.normal[4] = Vec3(0, 0, -1);
  r.offset[4] = -d.z_min;
  r.normal[5] = Vec3(0, 0, 1);
  r.offset[5] = d.z_max;
  r.center = d.center;
  for (int k = 0; k < kHalfSpaceCount; ++k)
    r.inv_slack[k] = 1.0 / (r.offset[k] - r.normal[k].dot(r.center));
  if (m.emitter_divergence) {
    // eq. 14 in the emitter frame p_l = R_lᵀ (p_s − b).
    r.has_cone = true;
    r.emitter_from_sensor = RotationFromEuler<double>(m.emitter_rotation).transpose();
    r.baseline = m.emitter_baseline;
    const double ta = std::tan((*m.emitter_divergence)[0] / 2.0);
    const double te = std::tan((*m.emitter_divergence)[1] / 2.0);
    r.cone_inv_tan2_az = 1.0 / (ta * ta);
    r.cone_inv_tan2_el = 1.0 / (te * te);
    r.center_emitter = r.emitter_from_sensor * (r.center - r.baseline);
    r.cone_at_center = EmitterConeFunction<double>(r, r.center_emitter);
  }
  return r;
}

double RegionRadius(const SensingRegion& r) {
  // The frustum of eq. 13 and 15-17 is the hull of its eight corners, and the distance from a
  // point is convex: its largest value is at a corner.
  double radius = 0;
  for (const double z : {r.z_min, r.z_max})
    for (const double sx : {-1.0, 1.0})
      for (const double sy : {-1.0, 1.0})
        radius = std::max(
            radius, (Vec3(sx * z * r.tan_half_az, sy * z * r.tan_half_el, z) - r.center).norm());
  return radius;
}

bool InReceiverPyramid(const SensingRegion& r, const Vec3& p) {
  return p.z() >= 0 && std::abs(p.x()) <= p.z() * r.tan_half_az &&
         std::abs(p.y()) <= p.z() * r.tan_half_el;
}

bool InEmitterCone(const SensingRegion& r, const Vec3& p) {
  if (!r.has_cone) return true;
  const Vec3 pl = r.emitter_from_sensor * (p - r.baseline);
  return pl.z() >= 0 && EmitterConeFunction<double>(r, pl) <= 0;
}

bool InDepthSlab(const SensingRegion& r, const Vec3& p) {
  return p.z() >= r.z_min && p.z() <= r.z_max;
}

bool InSensingRegion(const SensingRegion& r, const Vec3& p) {
  return InReceiverPyramid(r, p) && InEmitterCone(r, p) && InDepthSlab(r, p);
}

bool CenterStrictlyInside(const SensingRegion& r) {
  for (int k = 0; k < kHalfSpaceCount; ++k)
    if (!(r.offset[k] - r.normal[k].dot(r.center) > 0)) return false;
  if (r.has_cone && !(r.cone_at_center < 0 && r.center_emitter.z() > 0)) return false;
  return true;
}

double ExitDistance(const SensingRegion& r, const Vec3& v) {
  double l = kInf;
  for (int k = 0; k < kHalfSpaceCount; ++k) {
    const double av = r.normal[k].dot(v);
    if (av > 0) l = std::min(l, (r.offset[k] - r.normal[k].dot(r.center)) / av);
  }
  if (r.has_cone) {
    // Q(v_l) s² + 2 B(o_l, v_l) s + F_2(o_l) = 0: the smallest positive root s.
    const Vec3 vl = r.emitter_from_sensor * v;
    const Vec3& o = r.center_emitter;
    const double qa = EmitterConeFunction<double>(r, vl);
    const double qb = 2.0 * (o.x() * vl.x() * r.cone_inv_tan2_az +
                             o.y() * vl.y() * r.cone_inv_tan2_el - o.z() * vl.z());
    const double qc = r.cone_at_center;
    auto take = [&](double s) {
      if (s > 0) l = std::min(l, s);
    };
    if (qa == 0) {
      if (qb != 0) take(-qc / qb);
    } else {
      const double disc = qb * qb - 4 * qa * qc;
      if (disc >= 0) {
        const double sq = std::sqrt(disc);
        const double big = qb >= 0 ? (-qb - sq) / 2.0 : (-qb + sq) / 2.0;
        take(big / qa);
        if (big != 0) take(qc / big);
      }
    }
  }
  return l;
}

double GammaByExit(const SensingRegion& r, const Vec3& p) {
  const Vec3 d = p - r.center;
  const double l_t = d.norm();
  if (l_t == 0) return 0.0;               // eq. 20: v = 0 at O_c
  return l_t / ExitDistance(r, d / l_t);  // eq. 24
}

Vec3 EulerFromRotation(const Mat3& r) {
  // R = Rz(γ) Ry(ω) Rx(η): r(2,0) = −sin ω, r(2,1) = cos ω sin η, r(1,0) = sin γ cos ω.
  const double omega = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  double eta, gamma;
  if (std::abs(r(2, 0)) < 1.0 - 1e-12) {
    eta = std::atan2(r(2, 1), r(2, 2));
    gamma = std::atan2(r(1, 0), r(0, 0));
  } else {  // gimbal lock: put everything in η
    gamma = 0;
    eta = std::atan2(-r(1, 2), r(1, 1));
  }
  return {eta, omega, gamma};
}

SensorGeometry MakeSensorGeometry(const SensorModel& m, const DerivedRanges& d,
                                  const Application& app) {
  SensorGeometry g;
  g.region = MakeSensingRegion(m, d);
  g.tan_half_acceptable = std::tan(app.acceptable_view_angle / 2.0);
  g.decay = app.decay;
  g.view_angle = app.view_angle;
  g.two_sided = app.two_sided;
  return g;
}

namespace {

std::string Num(double x) {
  std::ostringstream os;
  os.precision(6);
  os << x;
  return os.str();
}

void RequireAngle(double rad, const std::string& file, const std::string& key) {
  if (!std::isfinite(rad) || rad <= 0 || rad >= kPi)
    throw InputError(file, key,
                     "must lie in the open interval (0, 180) degrees, got " + Num(RadToDeg(rad)));
}

void RequirePositive(double x, const std::string& file, const std::string& key,
                     const std::string& unit) {
  if (!std::isfinite(x) || x <= 0)
    throw InputError(file, key, "must be a positive finite number" + unit + ", got " + Num(x));
}

void RequireNonNegative(double x, const std::string& file, const std::string& key) {
  if (!std::isfinite(x) || x < 0)
    throw InputError(file, key, "must be a finite number >= 0, got " + Num(x));
}

void RequireFinite(const Vec3& v, const std::string& file, const std::string& key) {
  if (!v.allFinite()) throw InputError(file, key, "must be finite numbers");
}

}  // namespace

void ValidateApplication(const Application& app, const std::string& file) {
  RequireAngle(app.acceptable_view_angle, file, "application.acceptable_view_angle_deg");
  RequirePositive(app.decay, file, "application.decay", "");
  if (!std::isfinite(app.coverage_floor) || app.coverage_floor < 0 || app.coverage_floor >= 1)
    throw InputError(file, "application.coverage_floor",
                     "must lie in [0, 1), got " + Num(app.coverage_floor));
  if (app.required_resolution)
    RequirePositive(*app.required_resolution, file, "application.required_resolution", " (m)");
  if (!std::isfinite(app.segment_margin) || app.segment_margin < 0 || app.segment_margin >= 0.5)
    throw InputError(file, "application.occlusion.segment_margin",
                     "must lie in [0, 0.5), got " + Num(app.segment_margin));
}

void ValidateModel(const SensorModel& m, const Application& app, const std::string& file,
                   const std::string& prefix) {
  RequireAngle(m.receiver_fov_azimuth, file, prefix + ".receiver_fov_deg[0]");
  RequireAngle(m.receiver_fov_elevation, file, prefix + ".receiver_fov_deg[1]");
  if (m.emitter_divergence) {
    RequireAngle((*m.emitter_divergence)[0], file, prefix + ".emitter_divergence_deg[0]");
    RequireAngle((*m.emitter_divergence)[1], file, prefix + ".emitter_divergence_deg[1]");
  }
  if (m.width_px <= 0) throw InputError(file, prefix + ".pixels[0]", "must be a positive integer");
  if (m.height_px <= 0) throw InputError(file, prefix + ".pixels[1]", "must be a positive integer");
  RequirePositive(m.pulse_width_s * 1e9, file, prefix + ".pulse_width_ns", " (ns)");
  if (m.timer_resolution_s)
    RequirePositive(*m.timer_resolution_s * 1e9, file, prefix + ".timer_resolution_ns", " (ns)");
  RequirePositive(m.nominal_range, file, prefix + ".nominal_range", " (m)");
  RequireNonNegative(m.saturation_range, file, prefix + ".saturation_range");
  RequireNonNegative(m.configuration_range, file, prefix + ".configuration_range");
  RequireFinite(m.emitter_baseline, file, prefix + ".emitter_baseline");
  RequireFinite(m.emitter_rotation, file, prefix + ".emitter_rotation_deg");
  if (m.render_width_px < 0 || m.render_height_px < 0)
    throw InputError(file, prefix + ".depth_render", "must be positive integers");
  if (m.samples_per_pixel < 1 || m.samples_per_pixel > 64)
    throw InputError(file, prefix + ".samples_per_pixel", "must be an integer in [1, 64]");
  if (m.center) RequireFinite(*m.center, file, prefix + ".center");

  const DerivedRanges d = DeriveRanges(m, app);
  if (!(d.z_min < d.z_max)) {
    // Name the keys the two ends come from (eq. 4, 5).
    const double z_e = d.z_e;
    const char* low =
        z_e >= m.configuration_range && z_e >= m.saturation_range
            ? (m.timer_resolution_s.value_or(0) > m.pulse_width_s ? "timer_resolution_ns"
                                                                  : "pulse_width_ns")
        : m.saturation_range >= m.configuration_range ? "saturation_range"
                                                      : "configuration_range";
    const std::string high = m.nominal_range <= std::min(d.z_h, d.z_v)
                                 ? prefix + ".nominal_range"
                                 : std::string("application.required_resolution");
    throw InputError(file, prefix,
                     "the sensing region is empty: z_min = " + Num(d.z_min) + " m (from " + prefix +
                         "." + low + ") is not below z_max = " + Num(d.z_max) + " m (from " + high +
                         ") (model '" + m.name + "')");
  }
  const SensingRegion r = MakeSensingRegion(m, d);
  if (!CenterStrictlyInside(r)) {
    std::ostringstream os;
    os << "the centre O_c = [" << Num(d.center.x()) << ", " << Num(d.center.y()) << ", "
       << Num(d.center.z()) << "] m does not lie strictly inside the sensing region D_E";
    if (!m.center) os << " (the emitter cone misses the sensor axis: set a center)";
    throw InputError(file, prefix + (m.center ? ".center" : ""), os.str());
  }
}

}  // namespace flashcov
