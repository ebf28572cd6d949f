// The critical time step of the central difference, 2 / omega_max (docs/architecture.md, Time step): a safe
// block-Gershgorin bound and the sharp Lanczos estimate on the linearised operator.
#pragma once

#include <functional>
#include <limits>

#include "kernels/bond_forces.hpp"
#include "physics/body.hpp"
#include "run/parts/boundaries.hpp"
#include "run/parts/halo.hpp"

namespace numfrac {

// Critical time steps (s): 2 / omega_max.
struct StepBound {
  double gershgorin = 0.0;              // safe upper bound of omega_max (block Gershgorin), all modes
  double gershgorin_translation = 0.0;  // translational rows only
  double gershgorin_rotation = 0.0;     // rotational rows only
  double lanczos = 0.0;                 // sharp: Lanczos on the linearised operator, all modes
  double lanczos_translation = 0.0;     // sharp, with rotations held (0: not asked for)
  int lanczos_iterations = 0;           // of both Lanczos runs: one bond pass each, plus two per run (at rest, restore)
  double contact = std::numeric_limits<double>::infinity();  // s, 2/omega of the stiffest contact (contacts on)
};

// 2 / sqrt(omega2), or infinity for omega2 = 0.
double critical_step_of(double omega2);

// Block-Gershgorin bound of omega_max^2 over the free particles' rows (collective).
template <int D>
double gershgorin_omega2(const Body<D>& body, const BondAdjacency& adjacency, const Boundaries<D>& boundaries,
                         const Halo<D>& halo, bool translation, bool rotation);

// Lanczos estimate of omega_max^2 of M^-1/2 K M^-1/2 over the free particles (rotations: with their rotational
// rows), K applied by one-sided differences of the bond forces: bond_forces() evaluates them at the current
// state into the particles (after the ghost update it needs was started). Restores the state and its forces.
// Collective; the same bits on any rank count.
template <int D>
double lanczos_omega2(Body<D>& body, const Boundaries<D>& boundaries, Halo<D>& halo,
                      const std::function<void()>& bond_forces, bool rotations, int* iterations);

}  // namespace numfrac
