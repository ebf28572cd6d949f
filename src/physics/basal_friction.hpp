// The bed and the sliding laws of basal friction (docs/models/basal-friction.md).
#pragma once

#include <cmath>

#include "model/vec.hpp"

namespace numfrac {

// A bed surface: its height z_b over the horizontal position (x in 2D; x, y in 3D) and its unit upward normal
// there: a plane (PlaneBed, below) or a raster's bed (RasterBed, scene/raster_geometry.hpp).
class BedSurface {
 public:
  virtual ~BedSurface() = default;
  virtual double height(double x, double y) const = 0;  // m
  virtual Vec3 normal(double x, double y) const = 0;    // unit, pointing up, into the ice
  // Both at once (a height field looks its cell up once).
  virtual void height_and_normal(double x, double y, double& h, Vec3& n) const {
    h = height(x, y);
    n = normal(x, y);
  }

  // m: the distance of the point p (the vertical axis last) above the bed along its normal, (z - z_b) n_z:
  // exact for a plane, to first order in the slope's change for a height field. Negative below the bed.
  template <int D>
  double gap(const Vec<D>& p) const {
    const double y = D == 3 ? p[1] : 0.0;
    return (p[D - 1] - height(p[0], y)) * normal(p[0], y)[2];
  }
  // gap and normal_at with one look-up.
  template <int D>
  void gap_and_normal(const Vec<D>& p, double& gap_out, Vec<D>& normal_out) const {
    double h = 0.0;
    Vec3 n{};
    height_and_normal(p[0], D == 3 ? p[1] : 0.0, h, n);
    gap_out = (p[D - 1] - h) * n[2];
    for (int k = 0; k < D - 1; ++k) normal_out[k] = n[k];
    normal_out[D - 1] = n[2];
  }
  template <int D>
  Vec<D> normal_at(const Vec<D>& p) const {
    const Vec3 n = normal(p[0], D == 3 ? p[1] : 0.0);
    Vec<D> out;
    for (int k = 0; k < D - 1; ++k) out[k] = n[k];
    out[D - 1] = n[2];
    return out;
  }
};

// The plane through `point` with the upward normal `normal` (in 2D the components x and y of the scene, here
// stored as x and z: the vertical is the last component of the point and the normal).
class PlaneBed final : public BedSurface {
 public:
  // point, normal: the vertical component last (index 1 in 2D, 2 in 3D); dimension: 2 or 3.
  PlaneBed(const Vec3& point, const Vec3& normal, int dimension) {
    point_ = {{point[0], dimension == 3 ? point[1] : 0.0, point[dimension - 1]}};
    normal_ = {{normal[0], dimension == 3 ? normal[1] : 0.0, normal[dimension - 1]}};
    normal_ = (1.0 / norm(normal_)) * normal_;
  }
  double height(double x, double y) const override {
    return point_[2] - (normal_[0] * (x - point_[0]) + normal_[1] * (y - point_[1])) / normal_[2];
  }
  Vec3 normal(double, double) const override { return normal_; }

 private:
  Vec3 point_{}, normal_{};  // x, y, z with z vertical
};

// The basal shear stress tau_b (Pa) at the sliding speed u = |u| (m/s), opposing the sliding velocity:
// linear viscous tau_b = beta u; Weertman tau_b = C |u|^(1/m - 1) u, with |u|^2 + u_floor^2 in place of
// |u|^2 in the power so that the law is smooth at rest. (Coulomb friction is the bed wall's contact friction.)
struct LinearSliding {
  double beta = 0.0;  // Pa s/m
  double stress(double u) const { return beta * u; }
  double stress_over_speed(double) const { return beta; }  // Pa s/m: tau_b / u
};

struct WeertmanSliding {
  double c = 0.0;         // Pa (s/m)^(1/m)
  double m = 3.0;         // 1
  double u_floor = 1e-6;  // m/s
  double stress(double u) const { return u * stress_over_speed(u); }
  double stress_over_speed(double u) const { return c * std::pow(u * u + u_floor * u_floor, 0.5 * (1.0 / m - 1.0)); }
};

}  // namespace numfrac
