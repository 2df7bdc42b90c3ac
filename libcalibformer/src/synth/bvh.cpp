#include "calibformer/synth/bvh.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "intersect_impl.h"

namespace calibformer::synth {
namespace {

constexpr int kBins = 12;
constexpr uint32_t kMaxLeafSize = 6;
constexpr int kStackSize = 64;
constexpr float kBoundsPad = 1e-4f;  ///< [m]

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

int bin_of(float c, float lo, float scale) {
  return std::min(kBins - 1, static_cast<int>((c - lo) * scale));
}

/// Binned surface-area heuristic over the primitives idx[0, n): the cheapest split plane.
SplitChoice best_split(const int32_t* idx,
                       uint32_t n,
                       const std::vector<Eigen::AlignedBox3f>& boxes,
                       const std::vector<Vec3>& centroids,
                       const Eigen::AlignedBox3f& cbounds) {
  SplitChoice best;
  for (int axis = 0; axis < 3; ++axis) {
    const float extent = cbounds.sizes()[axis];
    if (extent <= 1e-6f) continue;
    const float lo = cbounds.min()[axis], scale = kBins / extent;
    std::array<Eigen::AlignedBox3f, kBins> bin_box;
    std::array<uint32_t, kBins> bin_count{};
    for (uint32_t i = 0; i < n; ++i) {
      const auto p = static_cast<size_t>(idx[i]);
      const auto b = static_cast<size_t>(bin_of(centroids[p][axis], lo, scale));
      bin_box[b].extend(boxes[p]);
      ++bin_count[b];
    }
    std::array<float, kBins> right_cost{};
    Eigen::AlignedBox3f acc;
    uint32_t cnt = 0;
    for (size_t b = kBins - 1; b > 0; --b) {
      acc.extend(bin_box[b]);
      cnt += bin_count[b];
      right_cost[b - 1] = static_cast<float>(cnt) * half_area(acc);
    }
    acc.setEmpty();
    cnt = 0;
    for (size_t b = 0; b + 1 < kBins; ++b) {
      acc.extend(bin_box[b]);
      cnt += bin_count[b];
      const float cost = static_cast<float>(cnt) * half_area(acc) + right_cost[b];
      if (cnt > 0 && cnt < n && cost < best.cost) best = {axis, static_cast<int>(b), cost};
    }
  }
  return best;
}

}  // namespace

/// Per-ray constants of the slab test: t = bound * inv - origin * inv, with the near bound
/// chosen by the direction's sign (no min/max per axis). Outside the anonymous namespace: the
/// lambdas of the member template Bvh::traverse capture it, and a capture of internal linkage in
/// a type of external linkage is what -Wsubobject-linkage warns of once sources are batched.
struct RaySlabs {
  float inv[3];
  float o_inv[3];
  int near[3];  ///< which corner of a box the ray meets first along each axis (0 min, 1 max)

  explicit RaySlabs(const Ray& ray) {
    for (int i = 0; i < 3; ++i) {
      const float d = ray.dir[i];
      // A zero component would give 0 * inf = NaN; a tiny one gives huge but finite t.
      const float safe = std::abs(d) < 1e-20f ? std::copysign(1e-20f, d) : d;
      inv[i] = 1.0f / safe;
      o_inv[i] = ray.origin[i] * inv[i];
      near[i] = inv[i] < 0.0f ? 1 : 0;
    }
  }
};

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
  const uint32_t n = end - begin;
  SplitChoice best;
  if (n > 2 && !cbounds.isEmpty() && depth + 1 < kStackSize) {
    best = best_split(&index_[begin], n, boxes, centroids, cbounds);
  }
  const bool leaf = best.axis < 0 || (n <= kMaxLeafSize && best.cost >= n * half_area(bounds));
  Node& nd = nodes_[node];
  for (int k = 0; k < 3; ++k) {  // padded so that rounding in the slab test never loses a hit
    nd.bounds[0][k] = bounds.min()[k] - kBoundsPad;
    nd.bounds[1][k] = bounds.max()[k] + kBoundsPad;
  }
  if (leaf) {
    nd.first = begin;
    nd.count = n;
    return;
  }
  const int axis = best.axis;
  const float lo = cbounds.min()[axis], scale = kBins / cbounds.sizes()[axis];
  const auto mid_it = std::partition(index_.begin() + begin, index_.begin() + end, [&](int32_t p) {
    return bin_of(centroids[static_cast<size_t>(p)][axis], lo, scale) <= best.bin;
  });
  const auto mid = static_cast<uint32_t>(mid_it - index_.begin());
  const auto left = static_cast<uint32_t>(nodes_.size());
  nd.first = left;
  nd.count = 0;
  nodes_.emplace_back();  // invalidates nd
  nodes_.emplace_back();
  build(left, begin, mid, boxes, centroids, depth + 1);
  build(left + 1, mid, end, boxes, centroids, depth + 1);
}

template <bool kAnyHit>
bool Bvh::traverse(const Ray& ray, float t_min, float t_max, Hit* hit) const {
  if (nodes_.empty() || leaf_prims_.empty()) return false;
  const RaySlabs r(ray);
  // Distance to where the ray enters a node's box, or INFINITY if it misses within [t_min, t_max].
  const auto enter = [&](const Node& n) {
    float t0 = t_min, t1 = t_max;
    for (int i = 0; i < 3; ++i) {
      const float t_near = n.bounds[r.near[i]][i] * r.inv[i] - r.o_inv[i];
      const float t_far = n.bounds[1 - r.near[i]][i] * r.inv[i] - r.o_inv[i];
      t0 = t_near > t0 ? t_near : t0;
      t1 = t_far < t1 ? t_far : t1;
    }
    return t0 <= t1 ? t0 : INFINITY;
  };
  struct Entry {
    uint32_t node;
    float t;  ///< where the ray enters it
  };
  Entry stack[kStackSize];
  int sp = 0;
  uint32_t node = 0;
  bool found = false;
  Hit tmp;
  if (enter(nodes_[0]) == INFINITY) return false;
  for (;;) {
    const Node& nd = nodes_[node];
    if (nd.count > 0) {
      for (uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
        if (detail::intersect_any_kind(leaf_prims_[i], ray, t_min, t_max, &tmp)) {
          if (kAnyHit) return true;
          t_max = tmp.t;
          tmp.primitive = index_[i];
          *hit = tmp;
          found = true;
        }
      }
    } else {
      const float tl = enter(nodes_[nd.first]), tr = enter(nodes_[nd.first + 1]);
      if (tl != INFINITY || tr != INFINITY) {
        const bool left_first = tl <= tr;
        const float t_second = left_first ? tr : tl;
        node = left_first ? nd.first : nd.first + 1;
        if (t_second != INFINITY) stack[sp++] = {left_first ? nd.first + 1 : nd.first, t_second};
        continue;
      }
    }
    // Pop, skipping nodes that begin beyond the nearest hit found since they were pushed.
    do {
      if (sp == 0) return found;
      --sp;
    } while (stack[sp].t > t_max);
    node = stack[sp].node;
  }
}

bool Bvh::intersect(const Ray& ray, float t_min, float t_max, Hit* hit) const {
  return traverse<false>(ray, t_min, t_max, hit);
}

bool Bvh::occluded(const Ray& ray, float t_min, float t_max) const {
  return traverse<true>(ray, t_min, t_max, nullptr);
}

}  // namespace calibformer::synth
