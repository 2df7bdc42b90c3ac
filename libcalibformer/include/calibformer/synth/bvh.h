#pragma once
/// @file Bounding volume hierarchy over primitives (binned SAH build, stack traversal).
#include <cstdint>
#include <vector>

#include "calibformer/synth/primitives.h"

namespace calibformer::synth {

/// Immutable BVH. Thread-safe for concurrent queries.
/// Example: Bvh bvh(prims); Hit hit; if (bvh.intersect(ray, 0.0f, 100.0f, &hit)) { ... }
class Bvh {
 public:
  Bvh() = default;
  explicit Bvh(std::vector<Primitive> primitives);

  /// Nearest hit with t in [t_min, t_max]; sets hit->primitive to the primitive's index.
  bool intersect(const Ray& ray, float t_min, float t_max, Hit* hit) const;
  /// Whether anything lies on the ray with t in [t_min, t_max] (any hit, for shadows).
  bool occluded(const Ray& ray, float t_min, float t_max) const;

  const std::vector<Primitive>& primitives() const { return primitives_; }
  int64_t num_nodes() const { return static_cast<int64_t>(nodes_.size()); }

 private:
  struct Node {
    float bounds[2][3];  ///< [0] = min corner, [1] = max corner
    uint32_t first;      ///< leaf: first primitive in leaf order; interior: left child (right = +1)
    uint32_t count;      ///< primitives in the leaf; 0 for an interior node
  };
  void build(uint32_t node,
             uint32_t begin,
             uint32_t end,
             const std::vector<Eigen::AlignedBox3f>& boxes,
             const std::vector<Vec3>& centroids,
             int depth);
  template <bool kAnyHit>
  bool traverse(const Ray& ray, float t_min, float t_max, Hit* hit) const;

  std::vector<Primitive> primitives_;  ///< in the caller's order
  std::vector<Primitive> leaf_prims_;  ///< the same, in leaf order
  std::vector<int32_t> index_;         ///< leaf order -> caller's primitive index
  std::vector<Node> nodes_;
};

}  // namespace calibformer::synth
