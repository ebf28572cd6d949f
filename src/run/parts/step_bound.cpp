#include "run/parts/step_bound.hpp"

#include <algorithm>
#include <cmath>

#include "integrate/stability.hpp"
#include "model/hash_random.hpp"
#include "partition/reproducible_sum.hpp"

namespace numfrac {

double critical_step_of(double omega2) {
  return omega2 > 0.0 ? 2.0 / std::sqrt(omega2) : std::numeric_limits<double>::infinity();
}

template <int D>
double gershgorin_omega2(const Body<D>& body, const BondAdjacency& adjacency, const Boundaries<D>& boundaries,
                         const Halo<D>& halo, bool translation, bool rotation) {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  double worst = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (!boundaries.free(a)) continue;
    double t_diag = 0.0, t_off = 0.0, r_diag = 0.0, r_off = 0.0;
    for (std::size_t s = adjacency.offset[a]; s < adjacency.offset[a + 1]; ++s) {
      const std::int32_t k = adjacency.bond[s];
      if (!b.alive[k]) continue;
      const std::int32_t q = adjacency.is_end_j[s] ? b.i[k] : b.j[k];
      const BondStiffness ks = body.stiffness_of(k);
      const double partner_free = boundaries.free(static_cast<std::size_t>(q)) ? 1.0 : 0.0;
      const double m = p.mass[a], I = p.inertia[a], mq = p.mass[q], Iq = p.inertia[q];
      const double translational = std::max(ks.axial, ks.shear);
      t_diag += translational / m;
      t_off += partner_free * translational / std::sqrt(m * mq);
      r_diag += ks.rotation / I;
      r_off += partner_free * ks.rotation_cross / std::sqrt(I * Iq);
      if (translation && rotation) {
        t_off += ks.coupling / std::sqrt(m * I) + partner_free * ks.coupling / std::sqrt(m * Iq);
        r_off += ks.coupling / std::sqrt(I * m) + partner_free * ks.coupling / std::sqrt(I * mq);
      }
    }
    if (translation) worst = std::max(worst, t_diag + t_off);
    if (rotation) worst = std::max(worst, r_diag + r_off);
  }
  return halo.max(worst);
}

template <int D>
double lanczos_omega2(Body<D>& body, const Boundaries<D>& boundaries, Halo<D>& halo,
                      const std::function<void()>& bond_forces, bool rotations, int* iterations) {
  Particles<D>& p = body.particles;
  constexpr int R = DimTraits<D>::rotational_dofs;
  const int per = D + (rotations ? R : 0);
  std::vector<std::size_t> free;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (boundaries.free(a)) free.push_back(a);
  // On several ranks the vectors are spread like the owned particles; ghosts follow each perturbation, and the
  // dot products are reproducible sums, so the bound has the same bits on any rank count.
  const Communicator* comm = halo.domain() ? &halo.domain()->comm() : nullptr;
  const std::vector<Vec<D>> x0 = p.position;
  const std::vector<Orientation<D>> q0 = p.orientation;
  // One-sided differences from the forces at the current state: one bond pass per iteration instead of two.
  // The O(h) truncation is ~1e-7 of K v at h = 1e-7 of the spacing, far below the Lanczos tolerance (1e-5).
  halo.start_update(p);
  bond_forces();
  const std::vector<Vec<D>> f_rest(p.force.begin(), p.force.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  const std::vector<AngularVector<D>> t_rest(p.torque.begin(),
                                             p.torque.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  const double spacing = body.length_scale;

  // Per free particle: sqrt(m) and sqrt(I), taken once (the divisions below keep the bits of dividing by
  // sqrt(m) in place).
  const std::size_t n_free = free.size();
  std::vector<double> sqrt_mass(n_free), sqrt_inertia(n_free);
  for (std::size_t n = 0; n < n_free; ++n) {
    sqrt_mass[n] = std::sqrt(p.mass[free[n]]);
    sqrt_inertia[n] = std::sqrt(p.inertia[free[n]]);
  }
  const auto n_free_signed = static_cast<std::ptrdiff_t>(n_free);

  // y = M^-1/2 K M^-1/2 v by a difference of the bond forces. Every loop is element-wise (or a max), so the
  // threads do not change the bits.
  auto apply = [&](const std::vector<double>& v, std::vector<double>& y) {
    double largest = 0.0;
#pragma omp parallel for schedule(static) reduction(max : largest)
    for (std::ptrdiff_t n = 0; n < n_free_signed; ++n) {
      const auto k = static_cast<std::size_t>(n) * static_cast<std::size_t>(per);
      for (int c = 0; c < D; ++c) largest = std::max(largest, std::fabs(v[k + c]) / sqrt_mass[n]);
      for (int c = D; c < per; ++c)
        largest = std::max(largest, std::fabs(v[k + c]) * p.radius[free[n]] / sqrt_inertia[n]);
    }
    largest = halo.max(largest);
    const double h = largest > 0.0 ? 1e-7 * spacing / largest : 1.0;
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t n = 0; n < n_free_signed; ++n) {
      const std::size_t a = free[n];
      const auto k = static_cast<std::size_t>(n) * static_cast<std::size_t>(per);
      for (int c = 0; c < D; ++c) p.position[a][c] = x0[a][c] + h * v[k + c] / sqrt_mass[n];
      if (rotations) {
        if constexpr (D == 2) {
          p.orientation[a] = q0[a] + h * v[k + D] / sqrt_inertia[n];
        } else {
          Vec3 phi;
          for (int c = 0; c < 3; ++c) phi[c] = h * v[k + D + c] / sqrt_inertia[n];
          p.orientation[a] = quat_from_rotation_vector(phi) * q0[a];
        }
      }
    }
    halo.start_update(p);
    bond_forces();
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t n = 0; n < n_free_signed; ++n) {
      const std::size_t a = free[n];
      const auto k = static_cast<std::size_t>(n) * static_cast<std::size_t>(per);
      const Vec<D> kx = (-1.0 / h) * (p.force[a] - f_rest[a]);
      for (int c = 0; c < D; ++c) y[k + c] = kx[c] / sqrt_mass[n];
      if (rotations) {
        if constexpr (D == 2) {
          y[k + D] = (-1.0 / h) * (p.torque[a] - t_rest[a]) / sqrt_inertia[n];
        } else {
          const Vec3 kr = (-1.0 / h) * (p.torque[a] - t_rest[a]);
          for (int c = 0; c < 3; ++c) y[k + D + c] = kr[c] / sqrt_inertia[n];
        }
      }
    }
  };
  LanczosSpace space;
  const auto free_total = halo.sum(static_cast<std::int64_t>(free.size()));
  space.global_size = static_cast<std::size_t>(free_total) * static_cast<std::size_t>(per);
  space.start = [&](std::size_t k) {
    return hashed_uniform(static_cast<std::uint64_t>(p.global_id[free[k / static_cast<std::size_t>(per)]]) *
                              static_cast<std::uint64_t>(per) +
                          k % static_cast<std::size_t>(per));
  };
  std::vector<double> terms;
  space.dot = [&](const std::vector<double>& x, const std::vector<double>& y) {
    terms.resize(x.size());
    const auto size = static_cast<std::ptrdiff_t>(x.size());
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t k = 0; k < size; ++k) terms[k] = x[k] * y[k];
    return comm ? reproducible_sum(terms, *comm) : reproducible_sum_local(terms);
  };
  const LanczosResult r = lanczos_largest(free.size() * static_cast<std::size_t>(per), apply, 60, 1e-5, space);
  if (iterations) *iterations = r.iterations;
  p.position = x0;
  p.orientation = q0;
  return r.largest;
}

template double gershgorin_omega2<2>(const Body<2>&, const BondAdjacency&, const Boundaries<2>&, const Halo<2>&, bool,
                                     bool);
template double gershgorin_omega2<3>(const Body<3>&, const BondAdjacency&, const Boundaries<3>&, const Halo<3>&, bool,
                                     bool);
template double lanczos_omega2<2>(Body<2>&, const Boundaries<2>&, Halo<2>&, const std::function<void()>&, bool, int*);
template double lanczos_omega2<3>(Body<3>&, const Boundaries<3>&, Halo<3>&, const std::function<void()>&, bool, int*);

}  // namespace numfrac
