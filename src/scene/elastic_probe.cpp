#include "scene/elastic_probe.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "kernels/bond_forces.hpp"

namespace numfrac {

namespace {

double dot_of(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) s += a[k] * b[k];
  return s;
}

// Conjugate gradients on K u = r0 restricted to the space `project` maps onto (K symmetric and positive
// there; apply(v, Kv), project(v) in place). On entry u = 0 and r the projected right-hand side; on exit u the
// solution and r its residual; rr is r.r on entry as the caller computed it. Stops when converged(r, r.r) or
// after max_iterations; returns the iterations.
template <class Apply, class Project, class Converged>
int projected_cg(Apply&& apply, Project&& project, std::vector<double>& u, std::vector<double>& r, double rr,
                 int max_iterations, Converged&& converged) {
  const std::size_t size = r.size();
  std::vector<double> d = r, q(size);
  int iterations = 0;
  for (; iterations < max_iterations && !converged(r, rr); ++iterations) {
    apply(d, q);
    project(q);
    const double step = rr / dot_of(d, q);
    for (std::size_t k = 0; k < size; ++k) {
      u[k] += step * d[k];
      r[k] -= step * q[k];
    }
    const double rr_new = dot_of(r, r);
    for (std::size_t k = 0; k < size; ++k) d[k] = r[k] + (rr_new / rr) * d[k];
    rr = rr_new;
  }
  return iterations;
}

}  // namespace

template <int D>
ElasticProbe probe_elasticity(const Body<D>& body, double force, double section, double end_zone, double margin,
                              double relative_residual) {
  Particles<D> p = body.particles;
  const Bonds<D>& bonds = body.bonds;
  BondAdjacency adjacency;
  adjacency.build(p, bonds);
  const std::vector<BondTypeRange> ranges = bond_type_ranges(bonds);
  BondWork<D> work;
  constexpr int R = DimTraits<D>::rotational_dofs;
  const std::size_t n = p.n_owned, per = D + R, size = n * per;

  Vec<D> lo = p.position[0], hi = p.position[0];
  for (std::size_t a = 0; a < n; ++a)
    for (int k = 0; k < D; ++k) {
      lo[k] = std::min(lo[k], p.position[a][k]);
      hi[k] = std::max(hi[k], p.position[a][k]);
    }
  // End loads, equal shares on each end zone.
  std::vector<double> rhs(size, 0.0);
  std::size_t n_left = 0, n_right = 0;
  for (std::size_t a = 0; a < n; ++a) {
    n_left += p.position[a][0] < lo[0] + end_zone;
    n_right += p.position[a][0] > hi[0] - end_zone;
  }
  for (std::size_t a = 0; a < n; ++a) {
    if (p.position[a][0] < lo[0] + end_zone) rhs[a * per] -= force / static_cast<double>(n_left);
    if (p.position[a][0] > hi[0] - end_zone) rhs[a * per] += force / static_cast<double>(n_right);
  }

  const std::vector<Vec<D>> x0 = p.position;
  const std::vector<Orientation<D>> q0 = p.orientation;
  // Unknowns: translations, and rotations times the radius (for conditioning).
  auto place = [&](const std::vector<double>& u, double h) {
    for (std::size_t a = 0; a < n; ++a) {
      for (int c = 0; c < D; ++c) p.position[a][c] = x0[a][c] + h * u[a * per + c];
      if constexpr (D == 2) {
        p.orientation[a] = q0[a] + h * u[a * per + 2] / p.radius[a];
      } else {
        Vec3 phi;
        for (int c = 0; c < 3; ++c) phi[c] = h * u[a * per + 3 + c] / p.radius[a];
        p.orientation[a] = quat_from_rotation_vector(phi) * q0[a];
      }
    }
  };
  auto forces = [&](std::vector<double>& out) {
    evaluate_bonds(p, bonds, body.laws(), ranges, work);
    gather_bond_forces(p, adjacency, work, n);
    for (std::size_t a = 0; a < n; ++a) {
      for (int c = 0; c < D; ++c) out[a * per + c] = p.force[a][c];
      if constexpr (D == 2) out[a * per + 2] = p.torque[a] / p.radius[a];
      else
        for (int c = 0; c < 3; ++c) out[a * per + 3 + c] = p.torque[a][c] / p.radius[a];
    }
  };
  std::vector<double> f_plus(size);
  auto apply = [&](const std::vector<double>& v, std::vector<double>& y) {
    double largest = 0.0;
    for (double x : v) largest = std::max(largest, std::fabs(x));
    const double h = largest > 0.0 ? 1e-6 * body.length_scale / largest : 1.0;
    place(v, h);
    forces(f_plus);
    place(v, -h);
    forces(y);
    for (std::size_t k = 0; k < size; ++k) y[k] = -(f_plus[k] - y[k]) / (2.0 * h);
  };
  // Rigid modes (translations; rotations: u = omega x (x - centre) with the particles' own rotation), projected
  // out of the residual and the search directions: the end loads of a random body balance in force but not
  // exactly in moment, and K's null space must not take up the remainder.
  constexpr int modes = D == 2 ? 3 : 6;
  std::vector<std::vector<double>> rigid(modes, std::vector<double>(size, 0.0));
  Vec<D> centre{};
  for (std::size_t a = 0; a < n; ++a) centre += (1.0 / static_cast<double>(n)) * x0[a];
  for (std::size_t a = 0; a < n; ++a) {
    const Vec<D> x = x0[a] - centre;
    for (int c = 0; c < D; ++c) rigid[c][a * per + c] = 1.0;
    if constexpr (D == 2) {
      rigid[2][a * per + 0] = -x[1];
      rigid[2][a * per + 1] = x[0];
      rigid[2][a * per + 2] = p.radius[a];
    } else {
      for (int w = 0; w < 3; ++w) {
        Vec3 omega{};
        omega[w] = 1.0;
        const Vec3 v = cross(omega, x);
        for (int c = 0; c < 3; ++c) rigid[3 + w][a * per + c] = v[c];
        rigid[3 + w][a * per + 3 + w] = p.radius[a];
      }
    }
  }
  for (int m = 0; m < modes; ++m) {
    for (int l = 0; l < m; ++l) {
      const double c = dot_of(rigid[m], rigid[l]);
      for (std::size_t k = 0; k < size; ++k) rigid[m][k] -= c * rigid[l][k];
    }
    const double length = std::sqrt(dot_of(rigid[m], rigid[m]));
    for (double& v : rigid[m]) v /= length;
  }
  auto project = [&](std::vector<double>& v) {
    for (const auto& mode : rigid) {
      const double c = dot_of(v, mode);
      for (std::size_t k = 0; k < size; ++k) v[k] -= c * mode[k];
    }
  };
  std::vector<double> u(size, 0.0), r = rhs;
  project(r);
  const double r0 = std::sqrt(dot_of(r, r));
  ElasticProbe out;
  out.iterations = projected_cg(apply, project, u, r, r0 * r0, 20000, [&](const std::vector<double>&, double rr) {
    return !(std::sqrt(rr) > relative_residual * r0);
  });

  // Least-squares affine fit of the displacement in the middle half, `margin` off the lateral faces.
  std::array<std::array<double, D>, D> M{}, b{};
  Vec<D> mean{};
  std::vector<std::size_t> chosen;
  for (std::size_t a = 0; a < n; ++a) {
    const Vec<D>& x = x0[a];
    bool in = x[0] > lo[0] + 0.25 * (hi[0] - lo[0]) && x[0] < hi[0] - 0.25 * (hi[0] - lo[0]);
    for (int k = 1; k < D; ++k) in = in && x[k] > lo[k] + margin && x[k] < hi[k] - margin;
    if (!in) continue;
    chosen.push_back(a);
    mean += x;
  }
  out.fitted = chosen.size();
  if (chosen.size() < static_cast<std::size_t>(4 * D)) return out;
  mean *= 1.0 / static_cast<double>(chosen.size());
  for (const std::size_t a : chosen) {
    const Vec<D> dx = x0[a] - mean;
    for (int k = 0; k < D; ++k) {
      for (int l = 0; l < D; ++l) M[k][l] += dx[k] * dx[l];
      for (int c = 0; c < D; ++c) b[c][k] += u[a * per + c] * dx[k];
    }
  }
  for (int k = 0; k < D; ++k) {  // Gauss-Jordan on the small SPD M, all right-hand sides at once
    const double pivot = M[k][k];
    for (int l = 0; l < D; ++l) M[k][l] /= pivot;
    for (int c = 0; c < D; ++c) b[c][k] /= pivot;
    for (int row = 0; row < D; ++row) {
      if (row == k) continue;
      const double f = M[row][k];
      for (int l = 0; l < D; ++l) M[row][l] -= f * M[k][l];
      for (int c = 0; c < D; ++c) b[c][row] -= f * b[c][k];
    }
  }
  double lateral = 0.0;
  for (int k = 1; k < D; ++k) lateral += b[k][k] / (D - 1);
  out.young = force / section / b[0][0];
  out.poisson = -lateral / b[0][0];
  return out;
}

template <int D>
PeriodicStress<D> periodic_stress(const Body<D>& body, const std::array<double, D * D>& strain, double thickness,
                                  double tolerance) {
  Particles<D> p = body.particles;
  const Bonds<D>& bonds = body.bonds;
  PeriodicCell cell = body.cell;
  for (int r = 0; r < D; ++r)
    for (int c = 0; c < D; ++c) cell.deformation[r][c] += strain[static_cast<std::size_t>(r * D + c)];
  BondAdjacency adjacency;
  adjacency.build(p, bonds, image_origins(p, body.images));
  const std::vector<BondTypeRange> ranges = bond_type_ranges(bonds);
  BondWork<D> work;
  constexpr int R = DimTraits<D>::rotational_dofs;
  const std::size_t n = p.n_owned, per = D + R, size = n * per;
  // The affine state: x -> F x for the owned particles, the images from them.
  for (std::size_t a = 0; a < n; ++a) {
    const Vec<D> x = p.position[a];
    for (int r = 0; r < D; ++r) {
      double y = 0.0;
      for (int c = 0; c < D; ++c) y += cell.deformation[r][c] * x[c];
      p.position[a][r] = y;
    }
  }
  refresh_images(p, cell, body.images);
  std::vector<Vec<D>> x0 = p.position;
  std::vector<Orientation<D>> q0 = p.orientation;
  // Unknowns: translations, and rotations times the radius (for conditioning), as in probe_elasticity.
  auto place = [&](const std::vector<double>& u, double h) {
    for (std::size_t a = 0; a < n; ++a) {
      for (int c = 0; c < D; ++c) p.position[a][c] = x0[a][c] + h * u[a * per + c];
      if constexpr (D == 2) {
        p.orientation[a] = q0[a] + h * u[a * per + 2] / p.radius[a];
      } else {
        Vec3 phi;
        for (int c = 0; c < 3; ++c) phi[c] = h * u[a * per + 3 + c] / p.radius[a];
        p.orientation[a] = quat_from_rotation_vector(phi) * q0[a];
      }
    }
    refresh_images(p, cell, body.images);
  };
  auto forces = [&](std::vector<double>& out) {
    evaluate_bonds(p, bonds, body.laws(), ranges, work);
    gather_bond_forces(p, adjacency, work, n);
    for (std::size_t a = 0; a < n; ++a) {
      for (int c = 0; c < D; ++c) out[a * per + c] = p.force[a][c];
      if constexpr (D == 2) out[a * per + 2] = p.torque[a] / p.radius[a];
      else
        for (int c = 0; c < 3; ++c) out[a * per + 3 + c] = p.torque[a][c] / p.radius[a];
    }
  };
  auto largest = [](const std::vector<double>& v) {
    double m = 0.0;
    for (const double x : v) m = std::max(m, std::fabs(x));
    return m;
  };
  // The uniform translations are the periodic cell's only zero modes.
  auto project = [&](std::vector<double>& v) {
    for (int c = 0; c < D; ++c) {
      double mean = 0.0;
      for (std::size_t a = 0; a < n; ++a) mean += v[a * per + c];
      mean /= static_cast<double>(n);
      for (std::size_t a = 0; a < n; ++a) v[a * per + c] -= mean;
    }
  };
  std::vector<double> f_plus(size), f_minus(size);
  auto apply = [&](const std::vector<double>& v, std::vector<double>& y) {
    const double m = largest(v);
    const double h = m > 0.0 ? 1e-6 * body.length_scale / m : 1.0;
    place(v, h);
    forces(f_plus);
    place(v, -h);
    forces(f_minus);
    for (std::size_t k = 0; k < size; ++k) y[k] = -(f_plus[k] - f_minus[k]) / (2.0 * h);
  };
  PeriodicStress<D> out;
  std::vector<double> residual(size), u(size), r(size);
  place(std::vector<double>(size, 0.0), 0.0);
  forces(residual);
  double bond_force = 0.0;
  for (const BondLoad<D>& load : work.load) bond_force = std::max(bond_force, norm(load.force_j));
  const double target = tolerance * bond_force;
  for (; out.newton_steps < 8 && largest(residual) > target; ++out.newton_steps) {
    // K u = residual by conjugate gradients, to a tenth of the target.
    std::fill(u.begin(), u.end(), 0.0);
    r = residual;
    project(r);
    out.iterations += projected_cg(apply, project, u, r, dot_of(r, r), 5000,
                                   [&](const std::vector<double>& v, double) { return !(largest(v) > 0.1 * target); });
    place(u, 1.0);
    x0 = p.position;
    q0 = p.orientation;
    forces(residual);
  }
  out.residual = bond_force > 0.0 ? largest(residual) / bond_force : 0.0;
  std::array<double, D * D> sum{};
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (!bonds.alive[k]) continue;
    const Vec<D> rij = p.position[bonds.j[k]] - p.position[bonds.i[k]];
    const Vec<D>& f = work.load[k].force_j;
    for (int row = 0; row < D; ++row)
      for (int col = 0; col < D; ++col) sum[static_cast<std::size_t>(row * D + col)] -= rij[row] * f[col];
  }
  const double volume = cell.template measure<D>() * (D == 2 ? thickness : 1.0);
  for (std::size_t c = 0; c < sum.size(); ++c) out.stress[c] = sum[c] / volume;
  return out;
}

template PeriodicStress<2> periodic_stress<2>(const Body<2>&, const std::array<double, 4>&, double, double);
template PeriodicStress<3> periodic_stress<3>(const Body<3>&, const std::array<double, 9>&, double, double);

template ElasticProbe probe_elasticity<2>(const Body<2>&, double, double, double, double, double);
template ElasticProbe probe_elasticity<3>(const Body<3>&, double, double, double, double, double);

}  // namespace numfrac
