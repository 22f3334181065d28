#include "photogrammetry/chi_square.h"

#include <cmath>
#include <limits>

namespace lvt::photogrammetry {
namespace {

// The regularised incomplete gamma functions P(a, x) and Q(a, x) = 1 - P. For x < a + 1 the
// power series of P converges fast; beyond, the continued fraction of Q does (evaluated with
// the modified Lentz method). Either way the other follows by 1 - (.), where it is not small.
double LogGammaPrefactor(double a, double x) { return a * std::log(x) - x - std::lgamma(a); }

double LowerSeries(double a, double x) {  // P(a, x), x < a + 1
  double term = 1.0 / a;
  double sum = term;
  for (int n = 1; n < 1000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::abs(term) < std::abs(sum) * 1e-16) break;
  }
  return sum * std::exp(LogGammaPrefactor(a, x));
}

double UpperContinuedFraction(double a, double x) {  // Q(a, x), x >= a + 1
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / kTiny;
  double d = 1.0 / b;
  double h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < 1e-16) break;
  }
  return std::exp(LogGammaPrefactor(a, x)) * h;
}

}  // namespace

double ChiSquareUpperTail(double x, int dof) {
  if (dof < 1 || std::isnan(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0.0) return 1.0;
  const double a = 0.5 * dof;
  const double half = 0.5 * x;
  return half < a + 1.0 ? 1.0 - LowerSeries(a, half) : UpperContinuedFraction(a, half);
}

double ChiSquareQuantile(double upper_tail_p, int dof) {
  if (dof < 1 || !(upper_tail_p > 0.0 && upper_tail_p < 1.0))
    return std::numeric_limits<double>::quiet_NaN();
  // The tail falls monotonically in x: bracket, then bisect (60 halvings of the bracket
  // reach double precision; the gate is computed once per point, so speed does not matter).
  double lo = 0.0;
  double hi = dof + 10.0;
  while (ChiSquareUpperTail(hi, dof) > upper_tail_p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-13 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (ChiSquareUpperTail(mid, dof) > upper_tail_p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace lvt::photogrammetry
