// What a bond event (a break, a melt) owes the energy ledger: shared by Fracture and Melting.
#pragma once

#include <cstddef>

#include "physics/body.hpp"

namespace numfrac {

// Whether bond k is booked on this rank: the rank that owns its end i.
template <int D>
bool books_bond_here(const Body<D>& body, std::size_t k) {
  return static_cast<std::size_t>(body.bonds.i[k]) < body.particles.n_owned;
}

// The energy a bond releases when it leaves the step at x_n carrying `load` and `energy` (U_n), with both ends'
// velocities at t + dt/2 (fresh ghosts). The leapfrog ledger counts a force's work over the step as the trapezoid
// 1/2 (F_n + F_n+1) . dx: a broken bond's F_n+1 is zero, and a bond that freezes stress-free at x_n stores at
// x_n+1 what its own half-step work takes (to second order), so either way of U_n the part 1/2 F_n . dx went
// into motion and the rest is released. This keeps the ledger exact through the event.
template <int D>
double released_bond_energy(const Body<D>& body, std::size_t k, const BondLoad<D>& load, double energy, double dt) {
  const Particles<D>& p = body.particles;
  const auto i = body.bonds.i[k], j = body.bonds.j[k];
  const double power = dot(load.force_j, p.velocity[j] - p.velocity[i]) +
                       angular_dot(load.torque_i, p.angular_velocity[i]) +
                       angular_dot(load.torque_j, p.angular_velocity[j]);
  return energy - 0.5 * dt * power;
}

}  // namespace numfrac
