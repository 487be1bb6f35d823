// The view: an orbit camera around a target point, z up.
//
// Pure math, no GL: the scene builder, the renderer and the tests share these
// matrices, so a test can project a world point to the pixel the renderer
// drew it at.
#pragma once

#include <sculpt/types.h>

#include <Eigen/Core>
#include <optional>

namespace sculpt {

/// Default orbit angles of a fitted view, radians: in the default scene, from
/// the front of the bar on the manipulators' side (+y), from its free (+x)
/// end, and above, so the bar, the wall and all three manipulators show.
inline constexpr double kDefaultAzimuth = 1.0472;    ///< 60 degrees about +z from +x
inline constexpr double kDefaultElevation = 0.4887;  ///< 28 degrees above the horizon

/// A point projected to the image.
struct PixelPoint {
  double x = 0.0;      ///< column, 0 at the left edge of the image (pixel centres at .5)
  double y = 0.0;      ///< row, 0 at the top edge
  double depth = 0.0;  ///< window depth, 0 (near plane) to 1 (far plane)
};

/// An orbit camera: the eye sits `distance` from `target`, in the direction
/// given by azimuth (about +z, from +x) and elevation (above the xy plane).
struct Camera {
  Vec3 target = Vec3::Zero();             ///< point looked at, m
  double distance = 1.0;                  ///< eye to target, m, > 0
  double azimuth = kDefaultAzimuth;       ///< radians, about +z from +x
  double elevation = kDefaultElevation;   ///< radians, in (-pi/2, pi/2)
  double fov_y = 0.6981317;               ///< vertical field of view, radians (40 degrees)

  /// Eye position, m.
  Vec3 eye() const;
  /// Unit vector from the eye to the target.
  Vec3 forward() const;
  /// Unit vector to the right of the view (horizontal).
  Vec3 right() const;
  /// Unit vector up in the view (perpendicular to forward and right).
  Vec3 up() const;
  /// Near clip distance, m: distance / 50.
  double near_clip() const { return distance / 50.0; }
  /// Far clip distance, m: distance * 20.
  double far_clip() const { return distance * 20.0; }

  /// World to eye coordinates (OpenGL convention: the eye looks down -z).
  Eigen::Matrix4d view_matrix() const;
  /// Eye to clip coordinates for an image of `aspect` = width / height.
  Eigen::Matrix4d projection_matrix(double aspect) const;
  /// Where world point p lands in a width x height image; empty behind the eye.
  std::optional<PixelPoint> project(const Vec3& p, int width, int height) const;

  /// Unit direction from the eye through pixel (x, y) of a width x height image
  /// (the inverse of project for the ray; x, y as PixelPoint's).
  Vec3 pixel_ray(double x, double y, int width, int height) const;

  /// Turns the view about the target by the angles, radians; elevation stays within +-89 degrees.
  void orbit(double d_azimuth, double d_elevation);
  /// Moves the eye towards the target: distance /= factor (factor > 0; > 1 zooms in).
  void zoom(double factor);
  /// Slides the target (and eye) in the view plane, by fractions of the view
  /// height at the target: dx to the right, dy up.
  void pan(double dx, double dy);
};

/// A camera at the given angles that frames `bounds` in an image of `aspect`,
/// its corners inside the central `fill` fraction of the image, target centred.
Camera fit_camera(const Box& bounds, double aspect, double azimuth = kDefaultAzimuth,
                  double elevation = kDefaultElevation, double fill = 1.0);

}  // namespace sculpt
