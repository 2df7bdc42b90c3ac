/// Cars: boxes with wheels in varied sizes and colours, parked in the parking lanes and driving
/// in the lanes (ahead of the ego vehicle, beside it, and oncoming).
#include <algorithm>
#include <cmath>

#include "street_builder_impl.h"

namespace calibformer::synth::detail {
namespace {

Vec3 rotate_yaw(const Vec3& v, float yaw) {
  const float c = std::cos(yaw), s = std::sin(yaw);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y(), v.z()};
}

Vec3 car_colour(core::KeyedRng& rng) {
  return pick(rng,
              {Vec3(0.7f, 0.7f, 0.7f), Vec3(0.72f, 0.72f, 0.7f), Vec3(0.42f, 0.43f, 0.45f),
               Vec3(0.03f, 0.03f, 0.03f), Vec3(0.1f, 0.1f, 0.11f), Vec3(0.45f, 0.03f, 0.03f),
               Vec3(0.04f, 0.09f, 0.3f), Vec3(0.02f, 0.04f, 0.12f), Vec3(0.05f, 0.15f, 0.07f),
               Vec3(0.6f, 0.45f, 0.05f), Vec3(0.45f, 0.38f, 0.28f), Vec3(0.25f, 0.25f, 0.27f)});
}

/// Length of the car that make_car will draw next from an identical stream.
float car_length(core::KeyedRng rng) {
  rng.uniform();  // colour choice
  return uniform(rng, 3.6, 5.1);
}

}  // namespace

std::vector<Primitive> make_car(
    StreetBuilder& b, core::KeyedRng& rng, float x, float y, float yaw) {
  const Vec3 colour = car_colour(rng);
  const float len = uniform(rng, 3.6, 5.1), wid = uniform(rng, 1.65, 1.95);
  const bool van = chance(rng, 0.15);
  const float clearance = uniform(rng, 0.15, 0.25);
  const float body_h = van ? uniform(rng, 1.1, 1.4) : uniform(rng, 0.5, 0.68);
  const float cabin_h = van ? uniform(rng, 0.35, 0.5) : uniform(rng, 0.48, 0.62);
  const float cabin_half = van ? 0.4f * len : uniform(rng, 0.24, 0.32) * len;
  const float cabin_off = van ? -0.08f * len : uniform(rng, -0.1, 0.0) * len;
  const float wheel_r = uniform(rng, 0.29, 0.36);
  Material paint;
  paint.kind = MaterialKind::kCarBody;
  paint.albedo = colour;
  paint.reflectance = 0.12f + 0.5f * colour.mean();
  paint.specular = uniform(rng, 0.2, 0.45);
  const uint16_t body = b.add_material(paint);
  paint.kind = MaterialKind::kCarCabin;
  const uint16_t cabin = b.add_material(paint);
  const uint16_t tire = b.add_material(
      material(MaterialKind::kTire, Vec3::Constant(0.03f), Vec3::Constant(0.4f), 0.05f, 0.0f, 51u));
  const Vec3 origin(x, y, 0.0f);
  std::vector<Primitive> parts;
  parts.push_back(make_box(origin + Vec3(0.0f, 0.0f, clearance + 0.5f * body_h),
                           Vec3(0.5f * len, 0.5f * wid, 0.5f * body_h), yaw, body));
  parts.push_back(make_box(origin + rotate_yaw(Vec3(cabin_off, 0.0f, 0.0f), yaw) +
                               Vec3(0.0f, 0.0f, clearance + body_h + 0.5f * cabin_h),
                           Vec3(cabin_half, 0.44f * wid, 0.5f * cabin_h), yaw, cabin));
  const Vec3 lateral = rotate_yaw(Vec3::UnitY(), yaw);
  const float wx = 0.5f * len - wheel_r - uniform(rng, 0.3, 0.5), wy = 0.5f * wid - 0.12f;
  for (const float sx : {-1.0f, 1.0f}) {
    for (const float sy : {-1.0f, 1.0f}) {
      parts.push_back(make_cylinder(origin + rotate_yaw(Vec3(sx * wx, sy * wy, wheel_r), yaw),
                                    lateral, wheel_r, 0.11f, tire));
    }
  }
  return parts;
}

namespace {

/// Rows of cars in the parking lanes, with random gaps; they face the lane's direction.
void add_parked_cars(StreetBuilder& b) {
  const RoadLayout& r = b.road();
  uint64_t id = 0;
  for (const int side : {-1, 1}) {
    const float width = side > 0 ? r.parking_left : r.parking_right;
    if (width <= 0.0f) continue;
    const float y = side > 0 ? r.y_left() - 0.5f * width : r.y_right() + 0.5f * width;
    for (float x = r.x_begin; x < r.x_end; ++id) {
      auto rng = b.rng(Stage::kParked, 2 * id);
      auto car_rng = b.rng(Stage::kParked, 2 * id + 1);
      x += chance(rng, 0.25) ? uniform(rng, 6.0, 25.0) : uniform(rng, 0.7, 3.0);
      const float len = car_length(car_rng);
      if (!b.near_crossing(x, x + len, 3.0f)) {
        const float yaw = (side > 0 ? static_cast<float>(M_PI) : 0.0f) + uniform(rng, -0.04, 0.04);
        const float y_car = y + uniform(rng, -0.15, 0.15);
        for (const Primitive& p : make_car(b, car_rng, x + 0.5f * len, y_car, yaw)) b.add(p);
      }
      x += len;
    }
  }
}

/// Traffic: a car ahead in the ego lane pulling away, oncoming cars, and on four-lane roads
/// cars in the other lane of the ego direction.
void add_moving_cars(StreetBuilder& b, const EgoTrajectory& ego, double duration_s) {
  const float lane = b.road().lane_width;
  const int n = b.road().lanes_per_direction;
  auto rng = b.rng(Stage::kMoving, 0);
  uint64_t id = 0;
  const auto moving = [&](float x, float y, float yaw, float speed) {
    auto car_rng = b.rng(Stage::kMoving, ++id);
    MovingObject mover;
    mover.parts = make_car(b, car_rng, x, y, yaw);
    mover.velocity = Vec3(speed, 0.0f, 0.0f);
    b.scene().movers.push_back(std::move(mover));
  };
  const auto ego_x = static_cast<float>(ego.x0_m);
  const auto ego_top_speed =
      static_cast<float>(ego.speed_mps + std::max(0.0, ego.accel_mps2 * duration_s));
  if (chance(rng, 0.6)) {
    moving(ego_x + uniform(rng, 14.0, 35.0), static_cast<float>(ego.lane_y_m), 0.0f,
           ego_top_speed + uniform(rng, 0.5, 2.5));
  }
  const auto oncoming = static_cast<int>(1 + rng.uniform_index(4));
  for (int k = 0; k < oncoming; ++k) {
    const auto lane_index = static_cast<float>(rng.uniform_index(static_cast<uint64_t>(n)));
    moving(ego_x + uniform(rng, 10.0, 160.0), (lane_index + 0.5f) * lane, static_cast<float>(M_PI),
           -uniform(rng, 6.0, 13.0));
  }
  if (n == 2) {
    const float other = ego.lane_y_m < -lane ? -0.5f * lane : -1.5f * lane;
    const auto count = static_cast<int>(rng.uniform_index(3));
    for (int k = 0; k < count; ++k) {
      moving(ego_x + uniform(rng, -40.0, 60.0), other, 0.0f, uniform(rng, 4.0, 14.0));
    }
  }
}

}  // namespace

void add_vehicles(StreetBuilder& b, const EgoTrajectory& ego, double duration_s) {
  add_parked_cars(b);
  add_moving_cars(b, ego, duration_s);
}

}  // namespace calibformer::synth::detail
