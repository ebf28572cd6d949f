// Sea level and hydrostatic water pressure (docs/models/water-pressure.md): small laws, no loops.
#pragma once

#include <cmath>
#include <numbers>

namespace numfrac {

// z_w(t) = mean + amplitude sin(2 pi t / period + phase) (m); a zero amplitude is a constant sea level.
struct SeaLevel {
  double mean = 0.0;       // m
  double amplitude = 0.0;  // m
  double period = 0.0;     // s, > 0 when amplitude != 0
  double phase = 0.0;      // rad

  double at(double t) const {
    return amplitude == 0.0 ? mean : mean + amplitude * std::sin(2.0 * std::numbers::pi * t / period + phase);
  }
};

// p = rho_w g (z_w - z) below z_w, 0 above. A flat patch of the surface whose heights spread uniformly over
// [z_c - e, z_c + e] carries the mean of p over that band: the integral of the clipped linear profile, so a
// patch that the waterline crosses carries its submerged share exactly.
struct HydrostaticPressure {
  double density = 0.0;  // kg/m^3
  double gravity = 0.0;  // m/s^2, |g|

  // Pa: the mean pressure on a patch centred at height z_c (m) with vertical half-extent e >= 0 (m).
  double on_patch(double sea_level, double z_c, double e) const {
    const double depth = sea_level - z_c;
    if (depth >= e) return density * gravity * depth;
    if (depth <= -e) return 0.0;
    const double wet = depth + e;  // the submerged height of the band, in (0, 2e)
    return density * gravity * wet * wet / (4.0 * e);
  }
  // Pa/m: -d/dz_c of on_patch, the pressure's mean downward gradient over the band: rho_w g times its submerged
  // share (a band of e = 0 is a point: rho_w g below z_w, 0 above).
  double downward_gradient(double sea_level, double z_c, double e) const {
    const double depth = sea_level - z_c;
    if (depth >= e) return depth > 0.0 || e > 0.0 ? density * gravity : 0.0;
    if (depth <= -e) return 0.0;
    return density * gravity * (depth + e) / (2.0 * e);
  }
};

}  // namespace numfrac
