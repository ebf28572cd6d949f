// Fretting diagnostics (docs/fretting.md): what an indenter's contact carries, particle by particle, and the
// contact figures measured from it.
//   indenter_contacts: per owned particle touching a rigid boundary, its position, the normal force, the
//     tangential spring's force and the Coulomb cap it is held to (physics/contact.hpp), so a pressure
//     distribution and the stick and slip zones can be read off the springs' state;
//   line_contact_figures: of those, for a 2D (line) contact, the load, the contact half-width a from the second
//     moment of the pressure (a Hertz distribution p0 sqrt(1 - x^2/a^2) has <x^2> = a^2/4), the peak pressure p0
//     of a least-squares fit of p^2 = p0^2 (1 - x^2/a^2), and the stick zone's half-width c from the second
//     moment of the friction margin mu f_n - |f_t| (Cattaneo's stick-zone deficit mu p0 (c/a) sqrt(1 - x^2/c^2)
//     has <x^2> = c^2/4).
// The normal force is the spring's k delta (Hertz: k_h delta^(3/2)) at the current positions, without the
// dashpot: the figures are meant for states at rest.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "run/simulation.hpp"

namespace numfrac {

template <int D>
struct IndenterContact {
  std::int64_t global_id = 0;
  Vec<D> offset{};            // m: the particle's position less the indenter's reference point
  Vec<D> normal{};            // unit, from the indenter to the particle
  double normal_force = 0.0;  // N, >= 0 (in 2D per the lattice's thickness, as every 2D force)
  Vec<D> tangential_force{};  // N, on the particle: -k_t xi
  double friction_cap = 0.0;  // N, mu times the normal force
  bool sliding = false;       // the tangential force is at the cap (within kSlidingTolerance of it)
};

// A spring within this fraction of its Coulomb cap counts as sliding.
inline constexpr double kSlidingTolerance = 1e-6;

// The contacts of rigid boundary b (walls first, then indenters: RigidBoundaries' order) with this rank's owned
// particles, in particle order. The simulation's state is the one after its last step.
template <int D>
std::vector<IndenterContact<D>> indenter_contacts(const Simulation<D>& sim, std::size_t b);

struct LineContactFigures {
  std::size_t touching = 0;        // particles
  double load = 0.0;               // N: the sum of the normal forces' components along -y
  double tangential = 0.0;         // N: the sum of the tangential forces' x components (on the flat)
  double half_width = 0.0;         // m, a = 2 sqrt(sum f x^2 / sum f)
  double peak_pressure_fit = 0.0;  // Pa, p0 of the fit of p^2 = p0^2 (1 - x^2/a^2)
  double peak_sample = 0.0;        // Pa, the largest f / (spacing thickness) over the contacts
  double stick_half_width = 0.0;   // m, c = 2 sqrt(sum m x^2 / sum m), m = cap - |f_t| (0 without friction margin)
  std::size_t stuck = 0;           // particles whose spring is below its cap
  double stuck_extent = 0.0;       // m: half the distance between the outermost stuck particles, plus half a spacing
};

// The figures of a line contact (2D, the flat's surface along x, the indenter above it) from the contacts, x
// measured from the indenter's reference point; `spacing` (m) the surface particles' spacing along x and
// `thickness` (m) the lattice's: pressures are f / (spacing thickness) (Pa), the peak one from the fit.
LineContactFigures line_contact_figures(const std::vector<IndenterContact<2>>& contacts, double spacing,
                                        double thickness);

// The damage under the pad (docs/fretting.md, "Damage"), from the particles of the damage region at their initial
// positions and the bonds between them, vertical = y in 2D, z in 3D:
//   cracks: the broken bonds joined when their midpoints are within a bond length (the longest, 1 % over), as
//     round one lattice cell; clusters of kMinCrackBonds or more; each crack's
//     depth (its deepest broken bond's midpoint below the surface), length (the midpoints' extent along their
//     principal direction), angle to the surface (of the plane, 3D, or line, 2D, the midpoints fit: the angle
//     between its normal and the vertical) and bend (the angle between the fits of its shallower and its deeper
//     half, split at the median depth: a straight crack has none);
//   platelets: live bonds between two particles that both have a broken bond are ligaments; the particles joined
//     by the other live bonds make components, those holding an anchored particle (a live bond out of the region;
//     none anchored: the largest) are the flat, the others joined through ligaments make pieces; a piece of
//     kMinPlateletParticles or more whose top is within near_surface of the surface and that the flat holds by
//     fewer than platelet_bonds ligaments is a platelet (a detached one by none);
//   wear: the particles that no live-bond path joins to the flat (detached fragments, loose particles).
struct DamageSite {
  std::int64_t global_id = 0;
  Vec3 position{};        // m, initial (z = 0 in 2D)
  double volume = 0.0;    // m^3: mass / density (in 2D of the lattice's thickness)
  bool anchored = false;  // has a live bond to a particle outside the region
};
struct DamageBond {
  std::int64_t a = 0, b = 0;  // the ends' global ids
  bool alive = true;
};
struct CrackFigures {
  std::size_t bonds = 0;
  double depth = 0.0;   // m
  double length = 0.0;  // m
  double angle = 0.0;   // degrees, 0 parallel to the surface, 90 perpendicular
  double bend = 0.0;    // degrees
};
struct FrettingDamage {
  std::vector<CrackFigures> cracks;  // longest first
  std::size_t platelets = 0;
  double platelet_volume = 0.0;                                      // m^3
  double wear_volume = 0.0;                                          // m^3
  std::vector<std::int64_t> platelet_particles, detached_particles;  // global ids, sorted
};
inline constexpr std::size_t kMinCrackBonds = 3;
inline constexpr std::size_t kMinPlateletParticles = 2;

// The damage of `sites` and the `bonds` between them (any order; bonds with an end outside `sites` are ignored).
// surface: the flat's top (m, vertical); near_surface (m): how close to it a platelet's top must be.
FrettingDamage measure_damage(int dimension, std::vector<DamageSite> sites, std::vector<DamageBond> bonds,
                              double surface, double near_surface, std::int64_t platelet_bonds);

// The principal directions of points' scatter: the unit vectors of the largest and the smallest variance
// (dimension 2 or 3; in 2D z is ignored) and the extent of the points along the first.
struct PrincipalAxes {
  Vec3 major{}, minor{};
  double extent = 0.0;
};
PrincipalAxes principal_axes(int dimension, const std::vector<Vec3>& points);

// The rank-count independent gathers the part needs at a cycle's end: the largest value over ranks, and every
// rank's values concatenated on the first rank (empty on the others).
struct FrettingReductions {
  std::function<double(double)> max_over_ranks;
  std::function<std::vector<double>(const std::vector<double>&)> gather_to_root;
};

// Fretting<D> ([fretting], docs/fretting.md): follows the driven indenter through its cycles. After every step it
// takes the indenter's position X (along x, from its start) and the tangential force Q it puts on the body (N,
// minus the x component of the contact force on the indenter) at the step's time, and adds the loop's work
// Q dX (trapezoids). At the end of each cycle it makes a row of fretting.csv (cycle_columns()); the steps of
// the recorded cycles make rows of fretting_loops.csv (loop_columns()).
template <int D>
class Fretting {
 public:
  // Throws InputError when the cycles do not fit the run's `steps` steps of dt.
  Fretting(const Scene& scene, const Simulation<D>& sim, std::int64_t steps, double dt);
  bool enabled() const { return enabled_; }

  static std::vector<std::string> cycle_columns();
  static std::vector<std::string> loop_columns();
  // After a step (collective at the end of a cycle: live bonds, the deepest broken bond over ranks through
  // max_over_ranks).
  void observe(const Simulation<D>& sim, const std::function<double(double)>& max_over_ranks);
  // The same on several ranks: the damage's particles and bonds are gathered on the first rank, whose rows alone
  // hold the damage columns (the others' are zero there).
  void observe(const Simulation<D>& sim, const FrettingReductions& ranks);
  static std::vector<std::string> damage_columns();
  // The recorded cycles' damage for the cross-section picture (fretting_damage.csv): cycle, kind (1 a broken
  // bond's midpoint, 2 a platelet's particle, 3 a detached particle), x, y, z (initial positions).
  std::vector<std::vector<double>> take_damage_rows() { return std::move(damage_rows_); }
  std::vector<std::vector<double>> take_cycle_rows() { return std::move(cycle_rows_); }
  std::vector<std::vector<double>> take_loop_rows() { return std::move(loop_rows_); }

 private:
  bool enabled_ = false;
  FrettingSpec spec_;
  std::size_t pad_ = 0;   // its index in RigidBoundaries
  double x0_ = 0.0;       // m, the pad's start x
  double surface_ = 0.0;  // m, the body's top (largest initial y in 2D, z in 3D; this rank's until known)
  bool surface_known_ = false;
  std::int64_t cycle_ = 0;  // 0-based cycle now running; cycles_ done
  bool have_last_ = false;
  double last_x_ = 0.0, last_q_ = 0.0;
  // The running cycle's sums and extremes.
  double work_ = 0.0, q_min_ = 0.0, q_max_ = 0.0, x_min_ = 0.0, x_max_ = 0.0, load_sum_ = 0.0;
  std::int64_t samples_ = 0;
  double rising_zero_ = 0.0, falling_zero_ = 0.0;  // X where Q crossed zero upwards / downwards
  bool rose_ = false, fell_ = false;
  double broken_before_ = 0.0;
  std::vector<std::vector<double>> cycle_rows_, loop_rows_, damage_rows_;
  std::vector<double> density_;  // kg/m^3 of each scene material
  double near_surface_ = 0.0;    // m: a particle diameter (the largest)
  // The damage region's particles and bonds of this rank, then the figures over all ranks.
  FrettingDamage damage(const Simulation<D>& sim, const FrettingReductions& ranks, bool recorded,
                        std::int64_t cycle_number);
};

}  // namespace numfrac
