// Periodic cell (docs/models/periodic.md): the axes that wrap, the cell's edges and its homogeneous
// deformation, and the image slots that carry bonds across the boundary. A bond that crosses a periodic face
// joins its end i to an image of end j: a particle slot after the owned ones and the ghosts whose state is its
// origin's, moved by a whole number of cell edges (deformed by the cell's F). The bond kernels read the image
// like any other particle; the adjacency lists the bond under the image's origin, so the origin gets the
// bond's load. Images are refreshed from their origins after every ghost update (run/parts/halo.hpp), so a
// bond reads the same bits on every rank that holds it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "model/particles.hpp"

namespace numfrac {

struct PeriodicCell {
  std::array<bool, 3> periodic{};  // per axis x, y, z
  Vec3 length{};                   // m, the undeformed cell's (the box shape's) edges
  Vec3 origin{};                   // m, the box's lower corner (where the contact search's primary cell starts)
  // Homogeneous deformation gradient of the cell: an image n cells away sits at F (n_x L_x, n_y L_y, n_z L_z)
  // from its origin. The identity for a rigid cell; the static probes set it to impose a strain.
  std::array<std::array<double, 3>, 3> deformation{{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}};
  // Simple shear of a running cell: F_xy = shear_rate * min(t, shear_until) is added to the deformation (x
  // along the flow, y across it), and images across y move along x at shear_rate * L_y while it grows.
  double shear_rate = 0.0;       // 1/s
  double shear_until = 1.0e300;  // s
  double time = 0.0;             // s, the time the images were last placed at
  bool any() const { return periodic[0] || periodic[1] || periodic[2]; }
  double shear_strain(double t) const { return shear_rate * std::min(t, shear_until); }
  double shear_strain_rate(double t) const { return t < shear_until ? shear_rate : 0.0; }
  // Volume (3D) or area (2D) of the deformed cell: det F times the product of the edges.
  template <int D>
  double measure() const {
    std::array<std::array<double, 3>, 3> F = deformation;
    F[0][1] += shear_strain(time);
    double det = F[0][0] * F[1][1] - F[0][1] * F[1][0];
    if (D == 3)
      det = F[0][0] * (F[1][1] * F[2][2] - F[1][2] * F[2][1]) - F[0][1] * (F[1][0] * F[2][2] - F[1][2] * F[2][0]) +
            F[0][2] * (F[1][0] * F[2][1] - F[1][1] * F[2][0]);
    double v = det;
    for (int k = 0; k < D; ++k) v *= length[k];
    return v;
  }
};

// One image slot: particle `slot` is particle `origin` moved by `cells` cell edges.
struct PeriodicImage {
  std::int32_t slot = 0, origin = 0;
  std::array<std::int8_t, 3> cells{};
};

// The displacement from an origin to its image `cells` away, at the cell's time.
template <int D>
Vec<D> image_shift(const PeriodicCell& cell, const std::array<std::int8_t, 3>& cells) {
  std::array<std::array<double, 3>, 3> F = cell.deformation;
  F[0][1] += cell.shear_strain(cell.time);
  Vec<D> s{};
  for (int k = 0; k < D; ++k) {
    if (cells[k] == 0) continue;
    const double edge = static_cast<double>(cells[k]) * cell.length[k];
    for (int c = 0; c < D; ++c) s[c] += F[c][k] * edge;
  }
  return s;
}

// The image's velocity less its origin's: the shearing cell carries the images across y along x.
template <int D>
Vec<D> image_velocity_shift(const PeriodicCell& cell, const std::array<std::int8_t, 3>& cells) {
  Vec<D> v{};
  if (cells[1] != 0) v[0] = cell.shear_strain_rate(cell.time) * static_cast<double>(cells[1]) * cell.length[1];
  return v;
}

using CellMatrix = std::array<std::array<double, 3>, 3>;

// The cell's deformation gradient at its time: the static deformation and the shear.
inline CellMatrix cell_gradient(const PeriodicCell& cell) {
  CellMatrix F = cell.deformation;
  F[0][1] += cell.shear_strain(cell.time);
  return F;
}

inline CellMatrix inverse(const CellMatrix& F) {
  const double c00 = F[1][1] * F[2][2] - F[1][2] * F[2][1], c01 = F[1][2] * F[2][0] - F[1][0] * F[2][2],
               c02 = F[1][0] * F[2][1] - F[1][1] * F[2][0];
  const double det = F[0][0] * c00 + F[0][1] * c01 + F[0][2] * c02;
  CellMatrix inv;
  inv[0] = {c00 / det, (F[0][2] * F[2][1] - F[0][1] * F[2][2]) / det, (F[0][1] * F[1][2] - F[0][2] * F[1][1]) / det};
  inv[1] = {c01 / det, (F[0][0] * F[2][2] - F[0][2] * F[2][0]) / det, (F[0][2] * F[1][0] - F[0][0] * F[1][2]) / det};
  inv[2] = {c02 / det, (F[0][1] * F[2][0] - F[0][0] * F[2][1]) / det, (F[0][0] * F[1][1] - F[0][1] * F[1][0]) / det};
  return inv;
}

// Where points lie in the periodic cell, for contacts across its faces (kernels/contacts.hpp, the contact
// ghosts of partition/domain.hpp). A point's fractional coordinates are s = F^-1 (x - origin) / L along the
// periodic axes; its primary copy is the one moved by whole cells into [0, 1) along each of them, and a copy
// of a primary point lies within `reach` of the primary cell only where s + e is in (-margin, 1 + margin),
// e in {-1, 0, 1} per periodic axis (margin = reach |row k of F^-1| / L_k: the reach across the faces).
template <int D>
struct CellFrame {
  const PeriodicCell* cell = nullptr;
  CellMatrix inverse_gradient{};
  std::array<double, 3> margin{};
  CellFrame(const PeriodicCell& c, double reach) : cell(&c), inverse_gradient(inverse(cell_gradient(c))) {
    for (int k = 0; k < D; ++k) {
      double row = 0.0;
      for (int q = 0; q < D; ++q) row += inverse_gradient[k][q] * inverse_gradient[k][q];
      margin[k] = reach * std::sqrt(row) / c.length[k];
    }
  }
  bool periodic(int k) const { return cell->periodic[static_cast<std::size_t>(k)]; }
  // Fractional coordinates of x along the periodic axes (0 along the others).
  Vec3 fractional(const Vec<D>& x) const {
    Vec3 s{};
    for (int k = 0; k < D; ++k) {
      if (!periodic(k)) continue;
      for (int q = 0; q < D; ++q) s[k] += inverse_gradient[k][q] * (x[q] - cell->origin[q]);
      s[k] /= cell->length[k];
    }
    return s;
  }
  // The whole cells that move a point of fractional coordinates s into the primary cell (within +-120).
  std::array<std::int8_t, 3> primary(const Vec3& s) const {
    std::array<std::int8_t, 3> n{};
    for (int k = 0; k < D; ++k)
      if (periodic(k)) n[k] = static_cast<std::int8_t>(std::clamp(-std::floor(s[k]), -120.0, 120.0));
    return n;
  }
  // f(e) for every copy e of a primary point (fractional coordinates s + its primary cells) that lies within
  // the reach of the primary cell, e = 0 first. All 3^k copies where `every` is set.
  template <class F>
  void for_each_copy(const Vec3& s_primary, F&& f, bool every = false) const {
    std::array<std::array<std::int8_t, 3>, 27> copies;
    std::size_t count = 1;
    copies[0] = {0, 0, 0};
    for (int k = 0; k < D; ++k) {
      if (!periodic(k)) continue;
      const std::size_t before = count;
      for (const std::int8_t e : {std::int8_t{1}, std::int8_t{-1}}) {
        const double t = s_primary[k] + e;
        if (!every && !(t > -margin[k] && t < 1.0 + margin[k])) continue;
        for (std::size_t q = 0; q < before; ++q) {
          copies[count] = copies[q];
          copies[count++][static_cast<std::size_t>(k)] = e;
        }
      }
    }
    for (std::size_t q = 0; q < count; ++q) f(copies[q]);
  }
  // The displacement d moved by whole cells to its nearest image (along the periodic axes).
  Vec<D> nearest(const Vec<D>& d) const {
    std::array<std::int8_t, 3> n{};
    bool any = false;
    for (int k = 0; k < D; ++k) {
      if (!periodic(k)) continue;
      double s = 0.0;
      for (int q = 0; q < D; ++q) s += inverse_gradient[k][q] * d[q];
      n[k] = static_cast<std::int8_t>(std::clamp(-std::round(s / cell->length[k]), -120.0, 120.0));
      any = any || n[k] != 0;
    }
    return any ? d + image_shift<D>(*cell, n) : d;
  }
};

// Places every image at its origin's state moved by its shift (origins are owned particles or ghosts already
// updated, never other images).
template <int D>
void refresh_images(Particles<D>& p, const PeriodicCell& cell, const std::vector<PeriodicImage>& images) {
  for (const PeriodicImage& image : images) {
    const auto s = static_cast<std::size_t>(image.slot), o = static_cast<std::size_t>(image.origin);
    p.position[s] = p.position[o] + image_shift<D>(cell, image.cells);
    p.velocity[s] = p.velocity[o] + image_velocity_shift<D>(cell, image.cells);
    p.orientation[s] = p.orientation[o];
    p.angular_velocity[s] = p.angular_velocity[o];
  }
}

// Per local particle: itself, or for an image its origin (what the adjacency lists a bond under). Empty when
// there are no images.
template <int D>
std::vector<std::int32_t> image_origins(const Particles<D>& p, const std::vector<PeriodicImage>& images) {
  if (images.empty()) return {};
  std::vector<std::int32_t> origin(p.size());
  for (std::size_t a = 0; a < origin.size(); ++a) origin[a] = static_cast<std::int32_t>(a);
  for (const PeriodicImage& image : images) origin[static_cast<std::size_t>(image.slot)] = image.origin;
  return origin;
}

}  // namespace numfrac
