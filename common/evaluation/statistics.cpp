#include "evaluation/statistics.h"

#include <algorithm>
#include <cstddef>

namespace lvt::evaluation {
namespace {

// `sorted` is ascending and not empty.
double NearestRank(const std::vector<double>& sorted, double share) {
  const auto rank = static_cast<std::size_t>(std::ceil(share * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

Stats Summarise(std::vector<double> values) {
  Stats s;
  s.n = static_cast<int>(values.size());
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.mean = Mean(values);
  s.median = values[values.size() / 2];
  s.p95 = NearestRank(values, 0.95);
  s.p99 = NearestRank(values, 0.99);
  s.max = values.back();
  return s;
}

double Percentile(std::vector<double> values, double share) {
  if (values.empty()) return std::nan("");
  std::sort(values.begin(), values.end());
  return NearestRank(values, share);
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return std::nan("");
  double sum = 0.0;
  for (double x : values) sum += x;
  return sum / static_cast<double>(values.size());
}

}  // namespace lvt::evaluation
