// Surface optics of the virtual lab's reflectors (thesis 3.2, figure 3.5): Fresnel reflectance
// of a smooth dielectric, so a floor reflects ~0.04 straight on and far more at the grazing
// angles under which the units see a marker's floor image.
#pragma once

#include <algorithm>
#include <cmath>

namespace lvt::sim {

// Fresnel power reflectances at the boundary from air (n = 1) into a dielectric of refractive
// index n, at angle of incidence theta (cos_incidence = cos theta, in [0, 1]); Born & Wolf 1.5.3:
//   r_s = (cos t - n cos t') / (cos t + n cos t'),  r_p = (n cos t - cos t') / (n cos t + cos t'),
// with Snell's sin t' = sin t / n. R = r^2. Precondition: n >= 1 (no total internal reflection).
struct FresnelReflectances {
  double s = 0.0;            // perpendicular (TE) polarisation
  double p = 0.0;            // parallel (TM): zero at Brewster's angle atan(n)
  double unpolarised = 0.0;  // (s + p) / 2: an LED's light is unpolarised
};

inline FresnelReflectances Fresnel(double cos_incidence, double n) {
  const double c = std::clamp(cos_incidence, 0.0, 1.0);
  const double sin_t = std::sqrt(1.0 - c * c) / n;
  const double c_t = std::sqrt(std::max(0.0, 1.0 - sin_t * sin_t));
  FresnelReflectances f;
  const double rs = (c - n * c_t) / (c + n * c_t);
  const double rp = (n * c - c_t) / (n * c + c_t);
  f.s = rs * rs;
  f.p = rp * rp;
  f.unpolarised = 0.5 * (f.s + f.p);
  return f;
}

}  // namespace lvt::sim
