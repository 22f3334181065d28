// Error distributions of the demo reports (offline static map and live run).
#pragma once

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

namespace lvt::cli {

// Distribution of a set of errors.
struct Stats {
  int n = 0;
  double mean = std::nan("");
  double median = std::nan("");
  double p95 = std::nan("");
  double p99 = std::nan("");
  double max = std::nan("");
};

inline Stats Summarise(std::vector<double> v) {
  Stats s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0.0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.median = v[v.size() / 2];
  // Nearest-rank percentile: the smallest value with at least that share of the set at or below.
  const auto percentile = [&](double share) {
    const auto rank = static_cast<std::size_t>(std::ceil(share * static_cast<double>(v.size())));
    return v[std::max<std::size_t>(rank, 1) - 1];
  };
  s.p95 = percentile(0.95);
  s.p99 = percentile(0.99);
  s.max = v.back();
  return s;
}

inline nlohmann::json StatsJson(const Stats& s) {
  using nlohmann::json;
  auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  return {{"n", s.n},
          {"mean", num(s.mean)},
          {"median", num(s.median)},
          {"p50", num(s.median)},
          {"p95", num(s.p95)},
          {"p99", num(s.p99)},
          {"max", num(s.max)}};
}

}  // namespace lvt::cli
