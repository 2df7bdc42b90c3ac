#include "calibformer/synth/bvh.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace calibformer::synth {
namespace {

constexpr int kBins = 12;
constexpr uint32_t kMaxLeafSize = 6;
constexpr int kStackSize = 64;

float half_area(const Eigen::AlignedBox3f& b) {
  if (b.isEmpty()) return 0.0f;
  const Vec3 d = b.sizes();
  return d.x() * d.y() + d.y() * d.z() + d.z() * d.x();
}

struct SplitChoice {
  int axis = -1;
  int bin = 0;  ///< primitives with bin index <= this go left
  float cost = INFINITY;
};

/// Distance to where the ray enters a node's box, or INFINITY when it misses within [t0, t1].
inline float enter_box(
    const float* lo, const float* hi, const Vec3& o, const Vec3& inv, float t0, float t1) {
  for (int i = 0; i < 3; ++i) {
    float a = (lo[i] - o[i]) * inv[i], b = (hi[i] - o[i]) * inv[i];
    if (a > b) std::swap(a, b);
    t0 = a > t0 ? a : t0;
    t1 = b < t1 ? b : t1;
  }
  return t0 <= t1 ? t0 : INFINITY;
}

}  // namespace

Bvh::Bvh(std::vector<Primitive> primitives) : primitives_(std::move(primitives)) {
  const auto n = static_cast<uint32_t>(primitives_.size());
  std::vector<Eigen::AlignedBox3f> boxes(n);
  std::vector<Vec3> centroids(n);
  index_.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    boxes[i] = primitive_bounds(primitives_[i]);
    centroids[i] = boxes[i].center();
    index_[i] = static_cast<int32_t>(i);
  }
  nodes_.reserve(2 * static_cast<size_t>(n) + 1);
  nodes_.emplace_back();
  build(0, 0, n, boxes, centroids, 0);
  leaf_prims_.reserve(n);
  for (const int32_t i : index_) leaf_prims_.push_back(primitives_[static_cast<size_t>(i)]);
}

void Bvh::build(uint32_t node,
                uint32_t begin,
                uint32_t end,
                const std::vector<Eigen::AlignedBox3f>& boxes,
                const std::vector<Vec3>& centroids,
                int depth) {
  Eigen::AlignedBox3f bounds, cbounds;
  for (uint32_t i = begin; i < end; ++i) {
    bounds.extend(boxes[static_cast<size_t>(index_[i])]);
    cbounds.extend(centroids[static_cast<size_t>(index_[i])]);
  }
  auto set_leaf = [&]() {
    Node& nd = nodes_[node];
    for (int k = 0; k < 3; ++k) nd.lo[k] = bounds.min()[k], nd.hi[k] = bounds.max()[k];
    nd.first = begin;
    nd.count = end - begin;
  };
  const uint32_t n = end - begin;
  if (n <= 2 || cbounds.isEmpty() || depth + 1 >= kStackSize) return set_leaf();
  const Vec3 extent = cbounds.sizes();
  SplitChoice best;
  for (int axis = 0; axis < 3; ++axis) {
    if (extent[axis] <= 1e-6f) continue;
    const float scale = kBins / extent[axis];
    std::array<Eigen::AlignedBox3f, kBins> bin_box;
    std::array<uint32_t, kBins> bin_count{};
    for (uint32_t i = begin; i < end; ++i) {
      const auto p = static_cast<size_t>(index_[i]);
      const int b =
          std::min(kBins - 1, static_cast<int>((centroids[p][axis] - cbounds.min()[axis]) * scale));
      bin_box[static_cast<size_t>(b)].extend(boxes[p]);
      ++bin_count[static_cast<size_t>(b)];
    }
    std::array<float, kBins> right_cost{};
    Eigen::AlignedBox3f acc;
    uint32_t cnt = 0;
    for (int b = kBins - 1; b > 0; --b) {
      acc.extend(bin_box[static_cast<size_t>(b)]);
      cnt += bin_count[static_cast<size_t>(b)];
      right_cost[static_cast<size_t>(b - 1)] = static_cast<float>(cnt) * half_area(acc);
    }
    acc.setEmpty();
    cnt = 0;
    for (int b = 0; b < kBins - 1; ++b) {
      acc.extend(bin_box[static_cast<size_t>(b)]);
      cnt += bin_count[static_cast<size_t>(b)];
      const float cost =
          static_cast<float>(cnt) * half_area(acc) + right_cost[static_cast<size_t>(b)];
      if (cnt > 0 && cnt < n && cost < best.cost) best = {axis, b, cost};
    }
  }
  const float leaf_cost = static_cast<float>(n) * half_area(bounds);
  if (best.axis < 0 || (n <= kMaxLeafSize && best.cost >= leaf_cost)) return set_leaf();
  const int axis = best.axis;
  const float scale = kBins / extent[axis];
  const auto mid_it = std::partition(index_.begin() + begin, index_.begin() + end, [&](int32_t p) {
    const float c = centroids[static_cast<size_t>(p)][axis];
    return std::min(kBins - 1, static_cast<int>((c - cbounds.min()[axis]) * scale)) <= best.bin;
  });
  const auto mid = static_cast<uint32_t>(mid_it - index_.begin());
  const auto left = static_cast<uint32_t>(nodes_.size());
  nodes_.emplace_back();
  nodes_.emplace_back();
  {
    Node& nd = nodes_[node];
    for (int k = 0; k < 3; ++k) nd.lo[k] = bounds.min()[k], nd.hi[k] = bounds.max()[k];
    nd.first = left;
    nd.count = 0;
  }
  build(left, begin, mid, boxes, centroids, depth + 1);
  build(left + 1, mid, end, boxes, centroids, depth + 1);
}

template <bool kAnyHit>
bool Bvh::traverse(const Ray& ray, float t_min, float t_max, Hit* hit) const {
  if (nodes_.empty() || leaf_prims_.empty()) return false;
  const Vec3 inv = ray.dir.cwiseInverse();
  uint32_t stack[kStackSize];
  int sp = 0;
  uint32_t node = 0;
  bool found = false;
  Hit tmp;
  if (enter_box(nodes_[0].lo, nodes_[0].hi, ray.origin, inv, t_min, t_max) == INFINITY) {
    return false;
  }
  for (;;) {
    const Node& nd = nodes_[node];
    if (nd.count > 0) {
      for (uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
        if (intersect_primitive(leaf_prims_[i], ray, t_min, t_max, &tmp)) {
          if (kAnyHit) return true;
          t_max = tmp.t;
          tmp.primitive = index_[i];
          *hit = tmp;
          found = true;
        }
      }
    } else {
      const uint32_t l = nd.first, r = nd.first + 1;
      const float tl = enter_box(nodes_[l].lo, nodes_[l].hi, ray.origin, inv, t_min, t_max);
      const float tr = enter_box(nodes_[r].lo, nodes_[r].hi, ray.origin, inv, t_min, t_max);
      if (tl != INFINITY && tr != INFINITY) {
        const bool left_first = tl <= tr;
        stack[sp++] = left_first ? r : l;
        node = left_first ? l : r;
        continue;
      }
      if (tl != INFINITY) {
        node = l;
        continue;
      }
      if (tr != INFINITY) {
        node = r;
        continue;
      }
    }
    // Pop, skipping nodes that now lie beyond the nearest hit.
    for (;;) {
      if (sp == 0) return found;
      node = stack[--sp];
      if (enter_box(nodes_[node].lo, nodes_[node].hi, ray.origin, inv, t_min, t_max) != INFINITY) {
        break;
      }
    }
  }
}

bool Bvh::intersect(const Ray& ray, float t_min, float t_max, Hit* hit) const {
  return traverse<false>(ray, t_min, t_max, hit);
}

bool Bvh::occluded(const Ray& ray, float t_min, float t_max) const {
  return traverse<true>(ray, t_min, t_max, nullptr);
}

}  // namespace calibformer::synth
