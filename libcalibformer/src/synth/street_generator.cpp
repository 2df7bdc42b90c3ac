#include "calibformer/synth/street_generator.h"

#include <cmath>

#include "street_builder_impl.h"

namespace calibformer::synth {
namespace detail {

uint16_t StreetBuilder::add_material(const Material& m) {
  scene_->materials.push_back(m);
  return static_cast<uint16_t>(scene_->materials.size() - 1);
}

bool StreetBuilder::near_crossing(float x0, float x1, float margin) const {
  for (const Crossing& c : scene_->road.crossings) {
    if (x1 > c.x0 - margin && x0 < c.x1 + margin) return true;
  }
  return false;
}

float StreetBuilder::kerb(int side) const {
  return side > 0 ? scene_->road.y_left() : -scene_->road.y_right();
}

float StreetBuilder::sidewalk_back(int side) const {
  return kerb(side) + (side > 0 ? scene_->road.sidewalk_left : scene_->road.sidewalk_right);
}

Vec3 pick(core::KeyedRng& rng, std::initializer_list<Vec3> colours) {
  const uint64_t i = rng.uniform_index(colours.size());
  return *(colours.begin() + i);
}

}  // namespace detail

namespace {

using detail::chance;
using detail::Stage;
using detail::uniform;

RoadLayout make_layout(const detail::StreetBuilder& b, float x_begin, float x_end) {
  auto rng = b.rng(Stage::kLayout, 0);
  RoadLayout r;
  r.lanes_per_direction = chance(rng, 0.35) ? 2 : 1;
  r.lane_width = uniform(rng, 3.0, 3.6);
  r.parking_right = chance(rng, 0.75) ? uniform(rng, 2.0, 2.5) : 0.0f;
  r.parking_left = chance(rng, 0.6) ? uniform(rng, 2.0, 2.5) : 0.0f;
  r.sidewalk_right = uniform(rng, 2.0, 4.5);
  r.sidewalk_left = uniform(rng, 2.0, 4.5);
  r.kerb_height = uniform(rng, 0.1, 0.18);
  r.line_width = uniform(rng, 0.11, 0.16);
  r.dash_length = uniform(rng, 2.5, 4.0);
  r.dash_gap = r.dash_length * uniform(rng, 1.5, 2.5);
  r.x_begin = x_begin;
  r.x_end = x_end;
  const float grey = uniform(rng, 0.06, 0.12);
  r.asphalt = Vec3(grey, grey, grey * uniform(rng, 0.95, 1.08));
  r.asphalt_reflectance = uniform(rng, 0.06, 0.14);
  const float pave = uniform(rng, 0.25, 0.45);
  r.paving = Vec3(pave, pave * 0.97f, pave * uniform(rng, 0.85, 0.97));
  r.verge = chance(rng, 0.6) ? Vec3(0.09f, 0.17f, 0.05f) : Vec3(0.3f, 0.27f, 0.22f);
  r.verge_reflectance = r.verge.y() > 0.15f ? 0.5f : 0.3f;
  r.texture_seed = static_cast<uint32_t>(rng.next_u64());
  const auto num_crossings = static_cast<int>(rng.uniform_index(3));
  float x = 25.0f;
  for (int i = 0; i < num_crossings; ++i) {
    x += uniform(rng, 15.0, 90.0);
    const float w = uniform(rng, 8.0, 14.0);
    if (x + w > x_end - 20.0f) break;
    r.crossings.push_back({x, x + w});
    x += w + 30.0f;
  }
  return r;
}

Lighting make_lighting(const detail::StreetBuilder& b) {
  auto rng = b.rng(Stage::kLighting, 0);
  Lighting l;
  const bool overcast = chance(rng, 0.3);
  const double el = rng.uniform(18.0, 60.0) * M_PI / 180.0, az = rng.uniform(0.0, 2.0 * M_PI);
  l.sun_dir =
      Vec3(static_cast<float>(std::cos(el) * std::cos(az)),
           static_cast<float>(std::cos(el) * std::sin(az)), static_cast<float>(std::sin(el)));
  const float sun = uniform(rng, 0.85, 1.15) * (overcast ? 0.2f : 1.0f);
  l.sun_rgb = Vec3(3.2f, 3.0f, 2.7f) * sun;
  l.ambient_rgb = overcast ? Vec3(1.2f, 1.2f, 1.25f) : Vec3(0.55f, 0.65f, 0.85f);
  l.sky_zenith = overcast ? Vec3(0.6f, 0.62f, 0.65f) : Vec3(0.16f, 0.33f, 0.75f);
  l.sky_horizon = overcast ? Vec3(0.8f, 0.81f, 0.83f) : Vec3(0.7f, 0.78f, 0.88f);
  l.clouds = overcast ? 0.9f : uniform(rng, 0.0, 0.55);
  l.haze_m = uniform(rng, 900.0, 2500.0);
  l.exposure = uniform(rng, 0.65, 1.35);
  l.white_balance = Vec3(1.0f + uniform(rng, -0.06, 0.06), 1.0f, 1.0f + uniform(rng, -0.06, 0.06));
  l.sky_seed = static_cast<uint32_t>(rng.next_u64());
  return l;
}

EgoTrajectory make_ego(const detail::StreetBuilder& b) {
  auto rng = b.rng(Stage::kEgo, 0);
  const RoadLayout& r = b.road();
  EgoTrajectory e;
  e.speed_mps = rng.uniform(4.0, 11.0);
  e.accel_mps2 = rng.uniform(-0.3, 0.5);
  const int lane = r.lanes_per_direction == 2 && chance(rng, 0.5) ? 1 : 0;
  e.lane_y_m = -(static_cast<double>(lane) + 0.5) * r.lane_width + rng.uniform(-0.25, 0.25);
  e.sway_m = rng.uniform(0.0, 0.25);
  e.sway_period_s = rng.uniform(4.0, 12.0);
  e.sway_phase_rad = rng.uniform(0.0, 2.0 * M_PI);
  e.pitch_amp_rad = rng.uniform(0.001, 0.006);
  e.roll_amp_rad = rng.uniform(0.001, 0.005);
  e.body_period_s = rng.uniform(0.8, 2.0);
  e.body_phase_rad = rng.uniform(0.0, 2.0 * M_PI);
  return e;
}

}  // namespace

SynthWorld generate_street(uint64_t seed, uint64_t sequence, double duration_s) {
  SynthWorld world;
  detail::StreetBuilder b(&world.scene, seed, sequence);
  // The drive's length needs the ego speed, which needs the lane layout only for y: draw the
  // speed from its own stream first, then lay out a street long enough for the LiDAR range.
  world.scene.road.lanes_per_direction = 1;
  const EgoTrajectory speed_only = make_ego(b);
  const double max_speed = speed_only.speed_mps + std::max(0.0, speed_only.accel_mps2) * duration_s;
  const auto length = static_cast<float>(max_speed * duration_s);
  world.scene.road = make_layout(b, -160.0f, length + 160.0f);
  world.ego = make_ego(b);
  world.scene.lighting = make_lighting(b);
  Material ground;
  ground.kind = MaterialKind::kGround;
  b.add_material(ground);  // material 0
  detail::add_sidewalk_slabs(b);
  detail::add_buildings(b);
  detail::add_vegetation(b);
  detail::add_street_furniture(b);
  detail::add_vehicles(b, world.ego, duration_s);
  return world;
}

}  // namespace calibformer::synth
