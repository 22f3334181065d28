// The chi-square distribution, for consistency gates stated as a false-alarm probability: a
// sum of k squared residuals, each divided by its standard deviation, is chi-square with k
// degrees of freedom when the noise model is right, so "refuse when it exceeds the (1 - p)
// quantile" refuses a fraction p of good measurements.
#pragma once

namespace lvt::photogrammetry {

// P(X > x) for X ~ chi-square(dof): the regularised upper incomplete gamma Q(dof/2, x/2).
// dof >= 1; x <= 0 gives 1.
double ChiSquareUpperTail(double x, int dof);

// The x with P(X > x) = upper_tail_p, for upper_tail_p in (0, 1) and dof >= 1; to ~1e-12
// relative. NaN outside those ranges.
double ChiSquareQuantile(double upper_tail_p, int dof);

}  // namespace lvt::photogrammetry
