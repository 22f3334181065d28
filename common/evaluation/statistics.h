// Error distributions: the one definition of mean, median and percentile behind every
// figure the demo reports and the accuracy tests compare.
#pragma once

#include <cmath>
#include <vector>

namespace lvt::evaluation {

// The distribution of a set of values. With no values, n is 0 and every figure is NaN, so
// that an empty set can never pass a bound.
struct Stats {
  int n = 0;
  double mean = std::nan("");
  double median = std::nan("");  // the upper median: element n/2 of the sorted set
  double p95 = std::nan("");
  double p99 = std::nan("");
  double max = std::nan("");
};

Stats Summarise(std::vector<double> values);

// Nearest-rank percentile: the smallest value with at least `share` (0..1] of the set at or
// below it. NaN for an empty set.
double Percentile(std::vector<double> values, double share);

// NaN for an empty set.
double Mean(const std::vector<double>& values);

}  // namespace lvt::evaluation
