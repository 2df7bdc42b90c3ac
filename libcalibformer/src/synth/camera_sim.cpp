#include "calibformer/synth/camera_sim.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "calibformer/core/keyed_rng.h"
#include "calibformer/core/parallel.h"

#include "noise_impl.h"

namespace calibformer::synth {
namespace {

constexpr uint64_t kCameraNoiseTag = 0x43414D4E4F495345ULL;  // "CAMNOISE"
constexpr float kSkyScale = 1.8f;        ///< sky radiance relative to a white sunlit wall
constexpr float kToneScale = 0.9f;       ///< tone curve 1 - exp(-k x)
constexpr float kShadowRange = 400.0f;   ///< [m]
constexpr float kOcclusionRange = 2.5f;  ///< upward ray for ambient occlusion under cars [m]
constexpr int64_t kRowChunk = 4;

/// Sun, sky light with crude occlusion, shadows, specular sky reflection and haze.
Vec3 shade(const SceneSnapshot& snap, const Ray& ray, const Hit& hit, float footprint) {
  const Lighting& L = snap.scene().lighting;
  const SurfaceSample s = snap.surface(ray, hit, footprint);
  const Vec3 p = ray.origin + hit.t * ray.dir;
  const Vec3& n = hit.normal;
  const Vec3 lift = p + n * 2e-3f;
  const float ndl = n.dot(L.sun_dir);
  float direct = 0.0f;
  if (ndl > 0.0f && !snap.occluded(Ray{lift, L.sun_dir}, kShadowRange)) direct = ndl;
  float sky = 0.55f + 0.45f * n.z();
  if (n.z() > 0.5f && snap.occluded(Ray{lift, Vec3::UnitZ()}, kOcclusionRange)) sky *= 0.35f;
  Vec3 c = s.albedo.cwiseProduct(L.sun_rgb * direct + L.ambient_rgb * sky);
  if (s.specular > 0.0f) {
    const float cos_i = std::min(1.0f, std::abs(ray.dir.dot(n)));
    const Vec3 r = ray.dir - 2.0f * ray.dir.dot(n) * n;
    const float m = 1.0f - cos_i, m2 = m * m;
    const float fresnel = s.specular * (0.3f + 0.7f * m2 * m2 * m);  // Schlick
    const Vec3 env = r.z() > 0.0f ? sky_radiance(L, r) : Vec3::Constant(0.06f);
    c = c * (1.0f - fresnel) + env * fresnel;
  }
  const float keep = std::exp(-hit.t / L.haze_m);
  return c * keep + L.sky_horizon * (kSkyScale * (1.0f - keep));
}

/// Tone curve and gamma, exposure e -> 255 (1 - exp(-k e))^(1/2.2) DN, tabulated on [0, 8]
/// (exp and pow per channel were the develop step's main cost); linear interpolation between
/// 8192 steps stays far below one DN, and the curve is flat (> 254.9 DN) beyond e = 8.
class ToneTable {
 public:
  ToneTable() {
    for (int i = 0; i <= kSteps; ++i) {
      const float e = kMaxExposure * static_cast<float>(i) / static_cast<float>(kSteps);
      table_[static_cast<size_t>(i)] =
          255.0f * std::pow(1.0f - std::exp(-kToneScale * e), 1.0f / 2.2f);
    }
  }
  float operator()(float e) const {
    const float x = std::clamp(e * (kSteps / kMaxExposure), 0.0f, static_cast<float>(kSteps));
    const auto i = std::min(static_cast<int>(x), kSteps - 1);
    const float f = x - static_cast<float>(i);
    return table_[static_cast<size_t>(i)] * (1.0f - f) + table_[static_cast<size_t>(i) + 1] * f;
  }

 private:
  static constexpr int kSteps = 8192;
  static constexpr float kMaxExposure = 8.0f;
  std::array<float, kSteps + 1> table_;
};

/// Approximately standard normal from one 64-bit draw (Irwin-Hall sum of four 16-bit uniforms).
float fast_normal(core::KeyedRng& rng) {
  const uint64_t r = rng.next_u64();
  float sum = 0.0f;
  for (int k = 0; k < 4; ++k) sum += static_cast<float>((r >> (16 * k)) & 0xFFFFu);
  return (sum / 65536.0f - 2.0f) * 1.7320508f;
}

/// Blur (cfg.blur of a 3x3 binomial mixed in), vignetting, exposure, tone curve, gamma, noise -> 8
/// bit.
void develop_row(const std::vector<Vec3>& radiance,
                 int64_t v,
                 const CameraConfig& cfg,
                 const Lighting& L,
                 const FrameKey& key,
                 uint8_t* out) {
  const int64_t w = cfg.width, h = cfg.height;
  core::KeyedRng rng(key.seed,
                     {kCameraNoiseTag, key.sequence, key.frame, static_cast<uint64_t>(v)});
  const float cx = 0.5f * static_cast<float>(w - 1), cy = 0.5f * static_cast<float>(h - 1);
  const float inv_r2 = 1.0f / (cx * cx + cy * cy);
  const float weights[3] = {0.25f, 0.5f, 0.25f};
  const auto b = static_cast<float>(cfg.blur);
  static const ToneTable tone;
  for (int64_t u = 0; u < w; ++u) {
    Vec3 blur = Vec3::Zero();
    for (int dv = -1; dv <= 1; ++dv) {
      const int64_t vv = std::clamp<int64_t>(v + dv, 0, h - 1);
      for (int du = -1; du <= 1; ++du) {
        const int64_t uu = std::clamp<int64_t>(u + du, 0, w - 1);
        blur += radiance[static_cast<size_t>(vv * w + uu)] * (weights[dv + 1] * weights[du + 1]);
      }
    }
    const Vec3 x = b * blur + (1.0f - b) * radiance[static_cast<size_t>(v * w + u)];
    const float du = static_cast<float>(u) - cx, dv = static_cast<float>(v) - cy;
    const float vig = 1.0f - static_cast<float>(cfg.vignetting) * (du * du + dv * dv) * inv_r2;
    for (int c = 0; c < 3; ++c) {
      const float e = x[c] * L.exposure * L.white_balance[c] * vig;
      const float dn = tone(e);
      const float sigma = static_cast<float>(cfg.read_noise_dn + cfg.shot_noise * std::sqrt(dn));
      const float noisy = dn + sigma * fast_normal(rng);
      out[3 * u + c] = static_cast<uint8_t>(std::clamp(std::lround(noisy), 0L, 255L));
    }
  }
}

/// The camera's rays: pixel (u, v) looks along R * normalise(K^-1 (u, v, 1)) for a pinhole,
/// along R * camera.unproject(u, v) for the other lens models.
struct PixelRays {
  const camera::Camera* camera;
  Eigen::Matrix3d K_inv;
  Eigen::Matrix3f R;  ///< camera -> world rotation
  Vec3 origin;        ///< camera centre in the world [m]
  float fx;           ///< [px], for the pixel footprint
};

/// First hits of one image row: depth, surface ids and (when `radiance` is set) shaded colour.
void trace_row(const SceneSnapshot& snapshot,
               const PixelRays& rays,
               int64_t v,
               bool colour,
               CameraImage* img,
               Vec3* radiance) {
  const Lighting& L = snapshot.scene().lighting;
  for (int64_t u = 0; u < img->width; ++u) {
    Eigen::Vector3d d =
        rays.K_inv * Eigen::Vector3d(static_cast<double>(u), static_cast<double>(v), 1.0);
    if (!rays.camera->is_pinhole() &&
        !rays.camera->unproject(Eigen::Vector2d(static_cast<double>(u), static_cast<double>(v)),
                                &d)) {
      continue;  // no ray: black, depth 0, sky surface
    }
    const Vec3 d_cam = d.normalized().cast<float>();
    const Ray ray{rays.origin, (rays.R * d_cam).normalized()};
    const auto i = static_cast<size_t>(v * img->width + u);
    Hit hit;
    if (snapshot.intersect(ray, 1e4f, &hit)) {
      img->depth[i] = hit.t * d_cam.z();
      img->surface[i] = surface_id(hit);
      if (colour) radiance[i] = shade(snapshot, ray, hit, hit.t / rays.fx);
    } else if (colour) {
      radiance[i] = sky_radiance(L, ray.dir);
    }
  }
}

}  // namespace

int32_t surface_id(const Hit& hit) { return (hit.primitive + 2) * 8 + hit.face; }

Vec3 sky_radiance(const Lighting& L, const Vec3& dir) {
  const float z = std::max(dir.z(), 0.0f);
  Vec3 c = L.sky_horizon + (L.sky_zenith - L.sky_horizon) * std::pow(z, 0.6f);
  const float sd = std::max(0.0f, dir.dot(L.sun_dir));
  const float sd2 = sd * sd, sd4 = sd2 * sd2;
  const float disk = sd > 0.99f ? std::exp(400.0f * std::log(sd)) : 0.0f;
  c += L.sun_rgb * (0.03f * sd4 * sd4 + 0.3f * disk);
  if (L.clouds > 0.0f && dir.z() > 0.02f) {
    const float px = dir.x() / dir.z() * 0.6f, py = dir.y() / dir.z() * 0.6f;
    const float n = 0.65f * detail::value_noise2(px, py, L.sky_seed) +
                    0.35f * detail::value_noise2(px * 3.1f, py * 3.1f, L.sky_seed + 1u);
    const float lo = 1.0f - L.clouds - 0.15f, hi = 1.0f - L.clouds + 0.25f;
    const float cover = std::clamp((n - lo) / (hi - lo), 0.0f, 1.0f) * std::min(1.0f, z * 4.0f);
    const Vec3 cloud = Vec3(0.82f, 0.83f, 0.85f) * (0.75f + 0.35f * n);
    c += (cloud - c) * cover;
  }
  return c * kSkyScale;
}

CameraImage render_camera(const SceneSnapshot& snapshot,
                          const geometry::Pose& T_world_camera,
                          const camera::Camera& camera,
                          const CameraConfig& cfg,
                          const FrameKey& key,
                          bool colour,
                          int threads) {
  CameraImage img;
  img.width = cfg.width;
  img.height = cfg.height;
  const auto n = static_cast<size_t>(cfg.width * cfg.height);
  img.depth.assign(n, 0.0f);
  img.surface.assign(n, CameraImage::kSkySurface);
  std::vector<Vec3> radiance(colour ? n : 0, Vec3::Zero());
  const Eigen::Matrix3d K = camera.K();
  const PixelRays rays{&camera, K.inverse(), T_world_camera.linear().cast<float>(),
                       T_world_camera.translation().cast<float>(), static_cast<float>(K(0, 0))};
  core::parallel_for(cfg.height, threads, kRowChunk, [&](int64_t v) {
    trace_row(snapshot, rays, v, colour, &img, colour ? radiance.data() : nullptr);
  });
  if (colour) {
    img.rgb.assign(3 * n, 0);
    const Lighting& L = snapshot.scene().lighting;
    core::parallel_for(cfg.height, threads, kRowChunk, [&](int64_t v) {
      develop_row(radiance, v, cfg, L, key, img.rgb.data() + 3 * v * cfg.width);
    });
  }
  return img;
}

}  // namespace calibformer::synth
