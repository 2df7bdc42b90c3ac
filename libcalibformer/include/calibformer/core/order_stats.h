#pragma once
/// @file Order statistics of samples, by partial reordering (std::nth_element, linear time).
#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

namespace calibformer::core {

/// The element of rank floor(q * (n - 1)) in ascending order, q in [0, 1]; NaN when `values` is
/// empty. Reorders `values`.
/// Example: percentile({4, 1, 3, 2}, 0.5) == 2.
template <typename T>
T percentile(std::vector<T>& values, double q) {
  if (values.empty()) return std::numeric_limits<T>::quiet_NaN();
  const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[static_cast<std::size_t>(k)];
}

/// The element of rank n / 2 in ascending order (the upper of the two middle ones when n is
/// even): always one of the samples. NaN when `values` is empty. Reorders `values`.
/// Example: upper_median({4, 1, 3, 2}) == 3.
template <typename T>
T upper_median(std::vector<T>& values) {
  if (values.empty()) return std::numeric_limits<T>::quiet_NaN();
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

/// The median: the middle element, or the mean of the two middle ones when n is even. NaN when
/// `values` is empty. Example: median({4, 1, 3, 2}) == 2.5.
template <typename T>
T median(std::vector<T> values) {
  if (values.empty()) return std::numeric_limits<T>::quiet_NaN();
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  if (values.size() % 2 == 1) return *mid;
  return (*mid + *std::max_element(values.begin(), mid)) / 2;
}

}  // namespace calibformer::core
