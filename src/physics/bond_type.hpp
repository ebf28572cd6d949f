// The table of bond types: each type is one law with its parameters. Bonds are stored grouped by type, so the
// force kernel runs one concrete law over each contiguous range (no per-bond branching on the law).
#pragma once

#include <string>
#include <vector>

#include "physics/beam.hpp"
#include "physics/fracture.hpp"
#include "physics/lennard_jones.hpp"

namespace numfrac {

enum class BondLawKind { shear_beam, euler_bernoulli, timoshenko, lennard_jones };
// Where the bond pass keeps its loads ([bonding] loads): stored evaluates each bond once and keeps its loads
// per bond for the per-particle gather (kernels/bond_forces.hpp); streamed evaluates each bond once and parks
// the partner's share only until the partner is summed, keeping no per-bond loads (kernels/bond_stream.hpp).
// The two give the same bits.
enum class BondLoads { stored, streamed };
enum class SectionShape { circular, square };

inline const char* law_name(BondLawKind k) {
  switch (k) {
    case BondLawKind::shear_beam: return "shear_beam";
    case BondLawKind::euler_bernoulli: return "euler_bernoulli";
    case BondLawKind::timoshenko: return "timoshenko";
    case BondLawKind::lennard_jones: return "lennard_jones";
  }
  return "?";
}

struct BondType {
  std::string name;  // "default" or the scene's bonding.types.NAME
  BondLawKind kind = BondLawKind::shear_beam;
  Beam beam;                     // shear_beam, euler_bernoulli, timoshenko
  LennardJones lj;               // lennard_jones
  StressSection stress_section;  // turns loads into stresses for the fracture criterion
  BondStrength strength;         // infinite: unbreakable

  bool is_beam() const { return kind != BondLawKind::lennard_jones; }
  BondStiffness stiffness(double rest_length) const {
    return is_beam() ? beam.stiffness(rest_length) : lj.stiffness(rest_length);
  }
  // Calls f(law) with the concrete law struct.
  template <class F>
  decltype(auto) with_law(F&& f) const {
    if (is_beam()) return f(beam);
    return f(lj);
  }
};

// The law parameters of every bond: its type's, or its own where bonds differ within a type (random packings,
// per-particle factors; Body::bond_law and friends).
struct BondLawTable {
  const std::vector<BondType>& types;
  const std::vector<Beam>& per_bond_law;  // empty: the types'
  const std::vector<StressSection>& per_bond_section;
  const std::vector<BondStrength>& per_bond_strength;

  const StressSection& section_of(std::uint16_t type, std::size_t k) const {
    return per_bond_section.empty() ? types[type].stress_section : per_bond_section[k];
  }
  const BondStrength& strength_of(std::uint16_t type, std::size_t k) const {
    return per_bond_strength.empty() ? types[type].strength : per_bond_strength[k];
  }
};

}  // namespace numfrac
