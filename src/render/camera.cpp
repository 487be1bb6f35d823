// Orbit camera matrices and framing (no GL here: the tests use the same math).
#include <sculpt/camera.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace sculpt {
namespace {

constexpr double kMaxElevation = 89.0 * std::numbers::pi / 180.0;

}  // namespace

Vec3 Camera::forward() const {
  const double ce = std::cos(elevation);
  return -Vec3(ce * std::cos(azimuth), ce * std::sin(azimuth), std::sin(elevation));
}

Vec3 Camera::right() const {
  // Horizontal: forward x z, normalised (elevation stays below 90 degrees).
  return Vec3(-std::sin(azimuth), std::cos(azimuth), 0.0);
}

Vec3 Camera::up() const { return right().cross(forward()); }

Vec3 Camera::eye() const { return target - distance * forward(); }

Eigen::Matrix4d Camera::view_matrix() const {
  const Vec3 f = forward(), r = right(), u = up(), e = eye();
  Eigen::Matrix4d v = Eigen::Matrix4d::Identity();
  v.block<1, 3>(0, 0) = r.transpose();
  v.block<1, 3>(1, 0) = u.transpose();
  v.block<1, 3>(2, 0) = -f.transpose();
  v(0, 3) = -r.dot(e);
  v(1, 3) = -u.dot(e);
  v(2, 3) = f.dot(e);
  return v;
}

Eigen::Matrix4d Camera::projection_matrix(double aspect) const {
  const double n = near_clip(), fa = far_clip();
  const double t = 1.0 / std::tan(0.5 * fov_y);
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = -(fa + n) / (fa - n);
  p(2, 3) = -2.0 * fa * n / (fa - n);
  p(3, 2) = -1.0;
  return p;
}

std::optional<PixelPoint> Camera::project(const Vec3& p, int width, int height) const {
  const Eigen::Vector4d clip = projection_matrix(static_cast<double>(width) / height) *
                               (view_matrix() * Eigen::Vector4d(p.x(), p.y(), p.z(), 1.0));
  if (clip.w() <= 0.0) return std::nullopt;
  const double nx = clip.x() / clip.w(), ny = clip.y() / clip.w(), nz = clip.z() / clip.w();
  return PixelPoint{0.5 * (nx + 1.0) * width, 0.5 * (1.0 - ny) * height, 0.5 * (nz + 1.0)};
}

Vec3 Camera::pixel_ray(double x, double y, int width, int height) const {
  const double t = std::tan(0.5 * fov_y);
  const double aspect = static_cast<double>(width) / height;
  const double nx = 2.0 * x / width - 1.0, ny = 1.0 - 2.0 * y / height;
  return (forward() + nx * t * aspect * right() + ny * t * up()).normalized();
}

void Camera::orbit(double d_azimuth, double d_elevation) {
  azimuth = std::remainder(azimuth + d_azimuth, 2.0 * std::numbers::pi);
  elevation = std::clamp(elevation + d_elevation, -kMaxElevation, kMaxElevation);
}

void Camera::zoom(double factor) {
  if (factor > 0.0 && std::isfinite(factor)) distance /= factor;
}

void Camera::pan(double dx, double dy) {
  const double view_height = 2.0 * distance * std::tan(0.5 * fov_y);
  target += view_height * (dx * right() + dy * up());
}

Camera fit_camera(const Box& bounds, double aspect, double azimuth, double elevation,
                  double fill) {
  Camera cam;
  cam.azimuth = azimuth;
  cam.elevation = std::clamp(elevation, -kMaxElevation, kMaxElevation);
  const Vec3 centre = 0.5 * (bounds.min + bounds.max);
  const Vec3 r = cam.right(), u = cam.up(), f = cam.forward();
  Vec3 corners[8];
  for (int i = 0; i < 8; ++i) {
    corners[i] = Vec3(i & 1 ? bounds.max.x() : bounds.min.x(), i & 2 ? bounds.max.y() : bounds.min.y(),
                      i & 4 ? bounds.max.z() : bounds.min.z());
  }
  // Centre the target on the box's extent across the view (orthographic
  // estimate), then back the eye off until every corner is inside the frustum.
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (const Vec3& c : corners) {
    const Vec3 d = c - centre;
    x_lo = std::min(x_lo, d.dot(r));
    x_hi = std::max(x_hi, d.dot(r));
    y_lo = std::min(y_lo, d.dot(u));
    y_hi = std::max(y_hi, d.dot(u));
  }
  cam.target = centre + 0.5 * (x_lo + x_hi) * r + 0.5 * (y_lo + y_hi) * u;
  const double ty = std::tan(0.5 * cam.fov_y) * fill;
  const double tx = ty * aspect;
  double dist = 0.0;
  for (const Vec3& c : corners) {
    const Vec3 d = c - cam.target;
    const double depth = d.dot(f);  // along the view, beyond the target
    dist = std::max(dist, std::abs(d.dot(r)) / tx - depth);
    dist = std::max(dist, std::abs(d.dot(u)) / ty - depth);
  }
  const double size = (bounds.max - bounds.min).norm();
  cam.distance = std::max(dist, std::max(size, 1e-6) * 0.5);
  return cam;
}

}  // namespace sculpt
