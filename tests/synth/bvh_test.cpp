#include "calibformer/synth/bvh.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "calibformer/core/keyed_rng.h"

namespace calibformer::synth {
namespace {

Vec3 random_vec(core::KeyedRng& rng, float lo, float hi) {
  return Vec3(static_cast<float>(rng.uniform(lo, hi)), static_cast<float>(rng.uniform(lo, hi)),
              static_cast<float>(rng.uniform(lo, hi)));
}

std::vector<Primitive> random_primitives(int n) {
  core::KeyedRng rng(7, {1});
  std::vector<Primitive> prims;
  for (int i = 0; i < n; ++i) {
    const Vec3 c = random_vec(rng, -20.0f, 20.0f);
    const Vec3 s = random_vec(rng, 0.05f, 2.0f);
    switch (i % 3) {
      case 0:
        prims.push_back(make_box(c, s, static_cast<float>(rng.uniform(-3.2, 3.2)), 0));
        break;
      case 1:
        prims.push_back(make_cylinder(c, random_vec(rng, -1.0f, 1.0f), s.x(), s.y(), 0));
        break;
      default:
        prims.push_back(make_ellipsoid(c, s, 0));
    }
  }
  return prims;
}

TEST(PrimitiveTest, BoxTurnedAboutZ) {
  // A 2 x 1 x 1 box turned by 90 deg spans x in [-0.5, 0.5], y in [-1, 1].
  const Primitive box = make_box(Vec3::Zero(), Vec3(1.0f, 0.5f, 0.5f), M_PI / 2, 0);
  Hit hit;
  ASSERT_TRUE(intersect_primitive(box, Ray{Vec3(-5, 0, 0), Vec3::UnitX()}, 0.0f, 100.0f, &hit));
  EXPECT_NEAR(hit.t, 4.5f, 1e-5f);
  EXPECT_NEAR(hit.normal.x(), -1.0f, 1e-5f);
  ASSERT_TRUE(intersect_primitive(box, Ray{Vec3(0, -5, 0), Vec3::UnitY()}, 0.0f, 100.0f, &hit));
  EXPECT_NEAR(hit.t, 4.0f, 1e-5f);
  EXPECT_FALSE(intersect_primitive(box, Ray{Vec3(-5, 0, 0.6f), Vec3::UnitX()}, 0.0f, 100.0f, &hit));
  EXPECT_FALSE(intersect_primitive(box, Ray{Vec3(-5, 0, 0), Vec3::UnitX()}, 0.0f, 4.0f, &hit));
}

TEST(PrimitiveTest, CylinderSideAndCap) {
  const Primitive cyl = make_cylinder(Vec3::Zero(), Vec3::UnitZ(), 0.5f, 1.0f, 0);
  Hit hit;
  ASSERT_TRUE(intersect_primitive(cyl, Ray{Vec3(-3, 0, 0.3f), Vec3::UnitX()}, 0.0f, 10.0f, &hit));
  EXPECT_NEAR(hit.t, 2.5f, 1e-5f);
  EXPECT_EQ(hit.face, 0);
  ASSERT_TRUE(intersect_primitive(cyl, Ray{Vec3(0.2f, 0, 5), -Vec3::UnitZ()}, 0.0f, 10.0f, &hit));
  EXPECT_NEAR(hit.t, 4.0f, 1e-5f);
  EXPECT_EQ(hit.face, 1);
  EXPECT_NEAR(hit.normal.z(), 1.0f, 1e-5f);
  EXPECT_FALSE(intersect_primitive(cyl, Ray{Vec3(-3, 0, 1.2f), Vec3::UnitX()}, 0.0f, 10.0f, &hit));
}

TEST(PrimitiveTest, EllipsoidAndBounds) {
  const Primitive e = make_ellipsoid(Vec3(1, 2, 3), Vec3(1, 2, 3), 0);
  Hit hit;
  ASSERT_TRUE(intersect_primitive(e, Ray{Vec3(1, -10, 3), Vec3::UnitY()}, 0.0f, 100.0f, &hit));
  EXPECT_NEAR(hit.t, 10.0f, 1e-4f);
  const auto b = primitive_bounds(e);
  EXPECT_NEAR(b.min().z(), 0.0f, 1e-6f);
  EXPECT_NEAR(b.max().y(), 4.0f, 1e-6f);
}

TEST(BvhTest, MatchesBruteForce) {
  const auto prims = random_primitives(600);
  const Bvh bvh(prims);
  core::KeyedRng rng(7, {2});
  int hits = 0;
  for (int k = 0; k < 3000; ++k) {
    const Ray ray{random_vec(rng, -25.0f, 25.0f), random_vec(rng, -1.0f, 1.0f).normalized()};
    Hit best, h;
    best.t = INFINITY;
    for (size_t i = 0; i < prims.size(); ++i) {
      if (intersect_primitive(prims[i], ray, 1e-4f, best.t, &h)) {
        best = h;
        best.primitive = static_cast<int32_t>(i);
      }
    }
    Hit got;
    const bool found = bvh.intersect(ray, 1e-4f, INFINITY, &got);
    ASSERT_EQ(found, std::isfinite(best.t)) << "ray " << k;
    EXPECT_EQ(bvh.occluded(ray, 1e-4f, INFINITY), found);
    if (!found) continue;
    ++hits;
    EXPECT_NEAR(got.t, best.t, 1e-4f) << "ray " << k;
    EXPECT_EQ(got.primitive, best.primitive) << "ray " << k;
  }
  EXPECT_GT(hits, 300);
}

TEST(BvhTest, EmptyAndRangeLimited) {
  const Bvh empty(std::vector<Primitive>{});
  Hit hit;
  EXPECT_FALSE(empty.intersect(Ray{}, 0.0f, 100.0f, &hit));
  const Bvh one({make_box(Vec3(10, 0, 0), Vec3::Constant(1.0f), 0.0f, 0)});
  EXPECT_TRUE(one.intersect(Ray{Vec3::Zero(), Vec3::UnitX()}, 0.0f, 100.0f, &hit));
  EXPECT_EQ(hit.primitive, 0);
  EXPECT_FALSE(one.occluded(Ray{Vec3::Zero(), Vec3::UnitX()}, 0.0f, 8.0f));
}

}  // namespace
}  // namespace calibformer::synth
