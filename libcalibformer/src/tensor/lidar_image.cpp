#include "calibformer/tensor/lidar_image.h"

#include <cmath>
#include <limits>

#include "../geometry/projector_impl.h"

namespace calibformer::tensor {
using geometry::LidarImageSpec;
using geometry::Pose;
using geometry::detail::Projector;

torch::Tensor project_lidar_image(const torch::Tensor& points,
                                  const Pose& T_cam_lidar,
                                  const LidarImageSpec& spec) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 4,
              "project_lidar_image: expected points [N, 4], got ", points.sizes());
  TORCH_CHECK(spec.width > 0 && spec.height > 0, "project_lidar_image: bad target size ",
              spec.width, "x", spec.height);
  if (!points.device().is_cpu()) return project_lidar_image_tensor(points, T_cam_lidar, spec);
  const auto p = points.to(torch::kFloat32).contiguous();
  auto out = torch::empty({2, spec.height, spec.width}, torch::kFloat32);
  geometry::project_lidar_image(p.data_ptr<float>(), p.size(0), T_cam_lidar, spec,
                                out.data_ptr<float>());
  return out;
}

torch::Tensor project_lidar_image_tensor(const torch::Tensor& points,
                                         const Pose& T_cam_lidar,
                                         const LidarImageSpec& spec) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 4,
              "project_lidar_image_tensor: expected points [N, 4], got ", points.sizes());
  const Projector proj(T_cam_lidar, spec);
  const auto opts = points.options().dtype(torch::kFloat64);
  const auto p32 = points.to(torch::kFloat32);
  const auto p = p32.to(torch::kFloat64);
  const auto m = torch::from_blob(const_cast<double*>(&proj.m[0][0]), {3, 4}, torch::kFloat64)
                     .to(points.device());
  const auto x = p.select(1, 0), y = p.select(1, 1), z = p.select(1, 2);
  const auto row = [&](int i) { return m[i][0] * x + m[i][1] * y + m[i][2] * z + m[i][3]; };
  const auto d = row(2);
  const auto u = row(0) / d + 0.5;
  const auto v = row(1) / d + 0.5;
  const auto valid = (d > 0) & (d <= proj.max_depth) & (u >= 0) & (u < proj.valid_w) & (v >= 0) &
                     (v < proj.valid_h);
  const auto keep = valid.nonzero().squeeze(1);
  const auto idx = (v.index_select(0, keep).floor() * static_cast<double>(spec.width) +
                    u.index_select(0, keep).floor())
                       .to(torch::kLong);
  const auto dsel = d.index_select(0, keep).to(torch::kFloat32);
  const int64_t plane = spec.width * spec.height;
  const auto f32 = opts.dtype(torch::kFloat32);
  const auto inf = std::numeric_limits<float>::infinity();
  const auto min_depth = torch::full({plane}, inf, f32).scatter_reduce(0, idx, dsel, "amin");
  const auto winner = dsel == min_depth.index_select(0, idx);
  const auto widx = idx.masked_select(winner);
  const auto worder = keep.masked_select(winner);
  const int64_t n = points.size(0);
  const auto first =
      torch::full({plane}, n, opts.dtype(torch::kLong)).scatter_reduce(0, widx, worder, "amin");
  const auto hit = first < n;
  const auto refl = p32.select(1, 3);
  auto intensity = torch::zeros({plane}, f32);
  const auto hit_pix = hit.nonzero().squeeze(1);
  intensity.index_put_({hit_pix}, refl.index_select(0, first.index_select(0, hit_pix)));
  auto depth = torch::where(hit, min_depth * static_cast<float>(1.0 / spec.max_depth_m),
                            torch::zeros_like(min_depth));
  return torch::stack({depth, intensity}, 0).reshape({2, spec.height, spec.width});
}

torch::Tensor calibration_flow(const torch::Tensor& points,
                               const Pose& T_init,
                               const Pose& T_cam_lidar,
                               const LidarImageSpec& spec,
                               int64_t stride) {
  TORCH_CHECK(points.dim() == 2 && points.size(1) == 4 && points.device().is_cpu(),
              "calibration_flow: expected CPU points [N, 4], got ", points.sizes(), " on ",
              points.device());
  TORCH_CHECK(stride >= 1 && spec.width > 0 && spec.height > 0, "calibration_flow: bad stride ",
              stride, " or size ", spec.width, "x", spec.height);
  const Projector init(T_init, spec), truth(T_cam_lidar, spec);
  const int64_t gw = (spec.width + stride - 1) / stride, gh = (spec.height + stride - 1) / stride;
  auto out = torch::zeros({3, gh, gw}, torch::kFloat32);
  float* fx = out.data_ptr<float>();
  float* fy = fx + gh * gw;
  float* count = fy + gh * gw;
  const auto p = points.to(torch::kFloat32).contiguous();
  const float* data = p.data_ptr<float>();
  const double s = static_cast<double>(stride);
  for (int64_t i = 0; i < p.size(0); ++i) {
    double u0 = 0, v0 = 0, d0 = 0, u1 = 0, v1 = 0, d1 = 0;
    if (!init.keep(data + 4 * i, &u0, &v0, &d0)) continue;
    truth.project(data + 4 * i, &u1, &v1, &d1);
    if (!(d1 > 0.0) || !std::isfinite(u1) || !std::isfinite(v1)) continue;
    const int64_t cell = static_cast<int64_t>(v0 / s) * gw + static_cast<int64_t>(u0 / s);
    fx[cell] += static_cast<float>((u1 - u0) / s);
    fy[cell] += static_cast<float>((v1 - v0) / s);
    count[cell] += 1.0f;
  }
  for (int64_t c = 0; c < gh * gw; ++c) {
    if (count[c] > 0) {
      fx[c] /= count[c];
      fy[c] /= count[c];
    }
  }
  return out;
}

}  // namespace calibformer::tensor
