// Body<D>: a built body - its particles and bonds, and the laws that join them (per bond type, or per bond
// where bonds of a type differ). The scene builders (src/scene/) make it; the simulation advances it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "model/bonds.hpp"
#include "model/group_sets.hpp"
#include "model/particles.hpp"
#include "model/periodic.hpp"
#include "physics/bond_type.hpp"
#include "physics/calibration.hpp"

namespace numfrac {

// What a random packing or an imported particle set became (for `numfrac check` and the tests).
struct PackingReport {
  bool generated = false;
  double packing_fraction = 0.0;             // of the solid in the bulk (area fraction in 2D)
  bool fraction_estimated_from_all = false;  // imported sets too small for an interior estimate
  double periodic_fraction = 0.0;            // generated: the jammed periodic tile's, before dilution
  double max_overlap = 0.0;                  // largest overlap / (r_i + r_j) among bonded or touching pairs
  std::size_t tile_particles = 0, tiles = 1;
  double periodic_radius_scale = 1.0;  // generated, periodic: the factor on the jammed tile's radii and positions
  long sweeps = 0;
  double generation_seconds = 0.0;
  std::size_t removed_diluted = 0, removed_unconnected = 0;
  std::size_t particles = 0;
  std::size_t interior_particles = 0;               // used for the bulk statistics and the calibration
  std::vector<std::size_t> coordination_histogram;  // interior particles with 0, 1, 2, ... bonds
  double mean_coordination_interior = 0.0, mean_coordination = 0.0;
  double radius_min = 0.0, radius_mean = 0.0, radius_max = 0.0;
  std::array<double, 5> radius_percentiles{};  // 10, 25, 50, 75, 90 %
  double bond_sum = 0.0;                       // S = (1/V) sum l^2 (A/l) w(alpha): E = E_b S (affine)
  std::vector<double> bond_modulus;            // Pa, E_b of each scene material
  double affine_young = 0.0;                   // Pa, of the built body, with its factors
  // calibration = "measured": the sample block and the two factors applied to every bond's law.
  bool measured = false;
  std::size_t sample_particles = 0;
  double sample_young_affine = 0.0, sample_poisson_affine = 0.0;  // measured with the affine bonds
  double sample_young = 0.0, sample_poisson = 0.0;                // measured after the correction
  double rotation_factor = 1.0;                                   // on k_bend, k_bend_cross, k_twist (sets nu)
  double stiffness_factor = 1.0;                                  // on every stiffness (sets E)
  int sample_probes = 0;
  long sample_iterations = 0;  // CG iterations of all the solves
};

// One body of a several-body scene: its particles are [first_particle, first_particle + particles) of the
// built body (global ids likewise), its bonds [first_bond, first_bond + bonds), its bond types
// [first_type, first_type + types).
struct BodyReport {
  std::string name;
  std::size_t first_particle = 0, particles = 0, first_bond = 0, bonds = 0, first_type = 0, types = 0;
  std::vector<int> materials;            // indices into Scene::materials
  double mass = 0.0;                     // kg
  std::optional<PackingReport> packing;  // what a packing body's generator or import made
};

template <int D>
struct Body {
  Particles<D> particles;
  Bonds<D> bonds;
  std::vector<BondType> bond_types;          // law parameters, indexed by Bonds::type; 0 is the default
  std::vector<BondCalibration> calibration;  // per bond type, for reports
  std::vector<std::size_t> group_size;       // particles per scene group
  GroupSets group_sets;                      // the distinct sets of groups particles are in (the same on every rank)
  // Strength factor of each particle for the particle-averaged criterion (disorder); empty = 1.
  std::vector<double> particle_strength_factor;
  // Per-bond parameters, where bonds differ within a type (random packings: radii and lengths differ;
  // per-particle stiffness or strength factors). Empty = the type's. Indexed like the bonds.
  std::vector<Beam> bond_law;
  std::vector<StressSection> bond_section;
  std::vector<BondStrength> bond_strength;
  // Each bond's temperature (deg C, the mean of its ends'), where a rheology reads the particles' temperatures
  // from a particle file (temperature = "particles"); empty otherwise.
  std::vector<double> bond_temperature;
  // 1 for a bond that melted and waits to refreeze (a rheology with refreeze_rate; it is broken meanwhile), 0
  // otherwise; empty without such a rheology.
  std::vector<std::uint8_t> bond_melted;
  std::optional<PackingReport> packing;  // what the packing generator or import made
  double length_scale = 0.0;             // m: lattice spacing, or the mean particle diameter
  // Periodic boundaries (model/periodic.hpp): the cell, and the image slots after the ghosts that the bonds
  // across a periodic face reach. Both empty for a body without periodic axes.
  PeriodicCell cell;
  std::vector<PeriodicImage> images;
  std::vector<BodyReport> bodies;  // several-body scenes only (on the building rank)

  // The per-bond arrays above, declared as fields (model/fields.hpp) like Bonds::fields(): optional, they
  // travel with their bond where the body has them (partition/migration.hpp).
  static constexpr auto bond_fields() {
    using B = Body;
    constexpr unsigned optional = kFieldTravels | kFieldOptional | kFieldCheckpointed;
    return std::make_tuple(Field<B, Beam>{"bond_law", "", optional, &B::bond_law},
                           Field<B, StressSection>{"bond_section", "", optional, &B::bond_section},
                           Field<B, BondStrength>{"bond_strength", "", optional, &B::bond_strength},
                           Field<B, double>{"bond_temperature", "deg C", optional, &B::bond_temperature},
                           Field<B, std::uint8_t>{"bond_melted", "", optional, &B::bond_melted});
  }

  // Calls f(law) with bond k's concrete law struct: its type's, or its own parameters.
  template <class F>
  decltype(auto) with_law_of(std::size_t k, F&& f) const {
    const BondType& type = bond_types[bonds.type[k]];
    if (bond_law.empty()) return type.with_law(f);
    if (type.is_beam()) return f(bond_law[k]);
    return f(lennard_jones_of(bond_law[k], bonds.rest_length[k]));
  }
  BondStiffness stiffness_of(std::size_t k) const {
    return with_law_of(k, [&](const auto& law) { return law.stiffness(bonds.rest_length[k]); });
  }
  const StressSection& section_of(std::size_t k) const {
    return bond_section.empty() ? bond_types[bonds.type[k]].stress_section : bond_section[k];
  }
  const BondStrength& strength_of(std::size_t k) const {
    return bond_strength.empty() ? bond_types[bonds.type[k]].strength : bond_strength[k];
  }
  BondLawTable laws() const { return {bond_types, bond_law, bond_section, bond_strength}; }
  // Each bond's end j as a particle of the body: the origin where the end is a periodic image (the bond graph
  // the partitioner and the reports see). Equal to bonds.j without images.
  std::vector<std::int32_t> origin_ends_j() const {
    std::vector<std::int32_t> j = bonds.j;
    if (images.empty()) return j;
    const std::vector<std::int32_t> origin = image_origins(particles, images);
    for (std::int32_t& end : j) end = origin[static_cast<std::size_t>(end)];
    return j;
  }
};

}  // namespace numfrac
