/// refine_edges: which edges does the edge alignment align, and where does each kind of edge
/// sample pull the estimate (docs/experiments/refine_kitti360_pitch.md, refine_ring_order.md)?
///
///   refine_edges image SEQUENCE --frame N --out OUT.png [--dy-cm DY]   the samples drawn
///   refine_edges pitch SEQUENCE [--deskew]              the turn each kind prefers at the truth
///   refine_edges breakdown SEQUENCE --from A --to B --dy-cm DY        alignment by kind, level
///   refine_edges gain SEQUENCE --frame N --pose RESULT.json --out OUT.png [--level 3]
///
/// All but `pitch` read the de-skewed frames; every one reads at most 40 frames.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "calibformer/io/image_io.h"
#include "calibformer/io/kitti_calib.h"
#include "calibformer/refine/visibility.h"

#include "study/drive.h"
#include "study/flags.h"
#include "study/refine_trials.h"

using namespace calibformer;
using namespace calibformer::study;

namespace {

struct EdgeArgs {
  DriveOptions drive;
  std::string sequence, out, pose;
  int frame = 0, from = 0, to = 0, level = 3;
  double dy_cm = 0.0;
  bool deskew = false;
};

/// The truth moved by dy_cm along camera y.
geometry::Pose moved_truth(const Drive& drive, double dy_cm) {
  geometry::Pose T = drive.calib.T_cam_lidar;
  T.translation().y() += dy_cm / 100.0;
  return T;
}

/// The camera's edge strength of one frame (grey), with the frame's LiDAR edge samples projected
/// at the truth moved by dy_cm along camera y: red runs vertically, green horizontally, blue a
/// reflectance edge (to see which structures an objective aligns).
void run_image(const EdgeArgs& a) {
  const Drive drive = load_drive(a.sequence, true, 40, a.drive);
  const auto& f = drive.frames.at(static_cast<size_t>(a.frame));
  const refine::ImageBase base = image_base(drive, static_cast<size_t>(a.frame));
  cv::Mat strength = cv::max(base.edge_strength[0], base.edge_strength[1]);
  cv::Mat grey8, rgb;
  strength.convertTo(grey8, CV_8U, 160.0);
  cv::cvtColor(grey8, rgb, cv::COLOR_GRAY2RGB);
  const geometry::Pose T = moved_truth(drive, a.dy_cm);
  int drawn = 0;
  for (const auto& e : f.lidar.edges) {
    const Eigen::Vector3d p = T * e.point.cast<double>();
    if (p.z() < 0.5) continue;
    const Eigen::Vector3d uv = f.camera.K() * p;
    const cv::Point c(static_cast<int>(uv.x() / uv.z()), static_cast<int>(uv.y() / uv.z()));
    if (c.x < 0 || c.y < 0 || c.x >= rgb.cols || c.y >= rgb.rows) continue;
    const cv::Scalar colour = e.reflectance ? cv::Scalar(60, 60, 255)
                              : e.orientation == refine::EdgeOrientation::kVertical
                                  ? cv::Scalar(255, 40, 40)
                                  : cv::Scalar(40, 255, 40);
    cv::circle(rgb, c, 1, colour, cv::FILLED);
    ++drawn;
  }
  io::write_image_rgb(a.out, rgb);
  std::printf("%s: %d edge samples drawn (of %zu)\n", a.out.c_str(), drawn, f.lidar.edges.size());
}

// ---- pitch ---------------------------------------------------------------------------------

constexpr int kKinds = 6;
const char* const kKindNames[kKinds] = {"vertical depth",           "vertical refl",
                                        "horiz depth, tops < 15 m", "horiz depth, tops >= 15 m",
                                        "horiz depth, bottoms",     "horiz refl"};
using PerKind = std::array<double, kKinds>;

int kind_of(const refine::EdgeSample& e) {
  if (e.orientation == refine::EdgeOrientation::kVertical) return e.reflectance ? 1 : 0;
  if (e.reflectance) return 5;
  if (e.near_is_first) return 4;  // the upper ring's return is the near one
  return e.point.norm() < 15.0F ? 2 : 3;
}

/// Mean edge alignment at T of each kind of sample over all frames, at the finest level
/// (bilinear in the field); `weight` gets each kind's summed weight.
PerKind alignment_by_kind(const Drive& drive, const geometry::Pose& T, PerKind* weight) {
  PerKind sum{}, w{};
  for (const auto& f : drive.frames) {
    const auto& L = f.image.levels.back();
    for (const auto& e : f.lidar.edges) {
      const Eigen::Vector3d p = T * e.point.cast<double>();
      double u = 0, v = 0;
      if (!refine::project_point(f.camera, f.image.width, f.image.height, p, &u, &v)) continue;
      if (u < 1 || v < 1 || u > f.image.width - 2 || v > f.image.height - 2) continue;
      const cv::Mat& field = L.edge_field[static_cast<int>(e.orientation)];
      const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
      const double fx = u - x0, fy = v - y0;
      const double value =
          (1 - fy) * ((1 - fx) * field.at<float>(y0, x0) + fx * field.at<float>(y0, x0 + 1)) +
          fy * ((1 - fx) * field.at<float>(y0 + 1, x0) + fx * field.at<float>(y0 + 1, x0 + 1));
      const int kind = kind_of(e);
      sum[kind] += e.weight * value;
      w[kind] += e.weight;
    }
  }
  PerKind mean{};
  for (int c = 0; c < kKinds; ++c) mean[c] = w[c] > 0 ? sum[c] / w[c] : 0.0;
  *weight = w;
  return mean;
}

/// Each kind's alignment at 0 and its maximum over the turns (a parabola through the three
/// turns around the largest).
void print_pitch(const std::vector<PerKind>& curve,
                 const PerKind& weight,
                 int steps,
                 double step_deg) {
  for (int c = 0; c < kKinds; ++c) {
    int best = 0;
    for (int k = 0; k <= 2 * steps; ++k) {
      if (curve[k][c] > curve[best][c]) best = k;
    }
    double peak = (best - steps) * step_deg;
    if (best > 0 && best < 2 * steps) {
      const double a = curve[best - 1][c], b = curve[best][c], d = curve[best + 1][c];
      const double den = a - 2 * b + d;
      if (den < 0) peak += 0.5 * (a - d) / den * step_deg;
    }
    std::printf("  %-26s weight %8.0f  alignment at 0 %.4f  maximum %.4f at %+.3f deg\n",
                kKindNames[c], weight[c], curve[steps][c], curve[best][c], peak);
  }
}

/// Where each kind of edge sample wants the camera turned: the truth turned by a about camera
/// x (the samples move vertically) and about camera y (horizontally), the edge alignment of
/// each kind of sample at the finest level over all frames, and the angle of its maximum. A
/// kind whose maximum lies off zero pulls the estimate off the truth.
void run_pitch(const EdgeArgs& a) {
  const Drive drive = load_drive(a.sequence, a.deskew, 40, a.drive);
  const int steps = 30;
  const double step_deg = 0.02;
  for (const int axis : {0, 1}) {
    std::vector<PerKind> curve(2 * steps + 1);
    PerKind weight{};
    for (int k = -steps; k <= steps; ++k) {
      Eigen::Vector3d euler = Eigen::Vector3d::Zero();
      euler[axis] = k * step_deg * kDegToRad;
      geometry::Pose R = geometry::Pose::Identity();
      R.linear() = geometry::rotation_from_euler(euler);
      PerKind w{};
      curve[k + steps] = alignment_by_kind(drive, R * drive.calib.T_cam_lidar, &w);
      if (k == 0) weight = w;
    }
    std::printf("\nturned about camera %c (finest level, %zu frames):\n", axis == 0 ? 'x' : 'y',
                drive.frames.size());
    print_pitch(curve, weight, steps, step_deg);
  }
}

// ---- breakdown and gain --------------------------------------------------------------------

/// Edge alignment of frames [from, to) at the truth and at the truth moved by dy_cm along
/// camera y, split by sample kind (vertical depth, horizontal depth, reflectance) and by level.
void run_breakdown(const EdgeArgs& a) {
  const Drive drive = load_drive(a.sequence, true, 40, a.drive);
  for (const double dy : {0.0, a.dy_cm}) {
    const geometry::Pose T = moved_truth(drive, dy);
    for (size_t level = 0; level < drive.frames.front().image.levels.size(); ++level) {
      double sum[3] = {0, 0, 0}, weight[3] = {0, 0, 0};
      for (int fi = a.from; fi < a.to; ++fi) {
        const auto& f = drive.frames.at(static_cast<size_t>(fi));
        const auto& L = f.image.levels[level];
        for (const auto& e : f.lidar.edges) {
          const Eigen::Vector3d p = T * e.point.cast<double>();
          if (p.z() < 0.5) continue;
          const Eigen::Vector3d uv = f.camera.K() * p;
          const int x = static_cast<int>(std::lround(uv.x() / uv.z()));
          const int y = static_cast<int>(std::lround(uv.y() / uv.z()));
          if (x < 0 || y < 0 || x >= f.image.width || y >= f.image.height) continue;
          const int kind = e.reflectance ? 2 : static_cast<int>(e.orientation);
          const cv::Mat& field = L.edge_field[static_cast<int>(e.orientation)];
          sum[kind] += e.weight * field.at<float>(y, x);
          weight[kind] += e.weight;
        }
      }
      std::printf(
          "dy %+5.1f cm, width %4.1f px: vertical %.4f (W %.0f)  horizontal %.4f (W %.0f)"
          "  reflectance %.4f (W %.0f)  all %.4f\n",
          dy, drive.frames.front().image.levels[level].edge_width_px, sum[0] / weight[0], weight[0],
          sum[1] / weight[1], weight[1], sum[2] / weight[2], weight[2],
          (sum[0] + sum[1] + sum[2]) / (weight[0] + weight[1] + weight[2]));
    }
  }
}

/// Per edge sample of one frame, its alignment (field of the given level) at a pose from a JSON
/// file minus at the truth, drawn at the truth's projection: green gains, red loses.
void run_gain(const EdgeArgs& a) {
  const Drive drive = load_drive(a.sequence, true, 40, a.drive);
  const auto& f = drive.frames.at(static_cast<size_t>(a.frame));
  const geometry::Pose T_other = io::read_pose_json(a.pose);
  const auto& L = f.image.levels.at(static_cast<size_t>(a.level));
  cv::Mat grey8, rgb;
  const refine::ImageBase base = image_base(drive, static_cast<size_t>(a.frame));
  cv::Mat strength = cv::max(base.edge_strength[0], base.edge_strength[1]);
  strength.convertTo(grey8, CV_8U, 120.0);
  cv::cvtColor(grey8, rgb, cv::COLOR_GRAY2RGB);
  auto project = [&](const geometry::Pose& T, const refine::EdgeSample& e, cv::Point* c) {
    const Eigen::Vector3d p = T * e.point.cast<double>();
    if (p.z() < 0.5) return false;
    const Eigen::Vector3d uv = f.camera.K() * p;
    *c = cv::Point(static_cast<int>(std::lround(uv.x() / uv.z())),
                   static_cast<int>(std::lround(uv.y() / uv.z())));
    return c->x >= 0 && c->y >= 0 && c->x < rgb.cols && c->y < rgb.rows;
  };
  double gain_left = 0, gain_right = 0, gain_by_kind[3] = {0, 0, 0};
  for (const auto& e : f.lidar.edges) {
    cv::Point p, q;
    if (!project(drive.calib.T_cam_lidar, e, &p) || !project(T_other, e, &q)) continue;
    const cv::Mat& field = L.edge_field[static_cast<int>(e.orientation)];
    const double g = e.weight * (field.at<float>(q.y, q.x) - field.at<float>(p.y, p.x));
    (p.x < rgb.cols / 2 ? gain_left : gain_right) += g;
    gain_by_kind[e.reflectance ? 2 : static_cast<int>(e.orientation)] += g;
    const int level8 = static_cast<int>(std::min(255.0, 80.0 + 400.0 * std::fabs(g)));
    cv::circle(rgb, p, 2, g > 0 ? cv::Scalar(0, level8, 0) : cv::Scalar(level8, 0, 0), cv::FILLED);
  }
  io::write_image_rgb(a.out, rgb);
  std::printf(
      "gain: left half %.2f, right half %.2f; vertical %.2f, horizontal %.2f, "
      "reflectance %.2f\n",
      gain_left, gain_right, gain_by_kind[0], gain_by_kind[1], gain_by_kind[2]);
}

// ---- command line --------------------------------------------------------------------------

/// A subcommand reading SEQUENCE with the feature and frame flags.
CLI::App* add_edge_command(CLI::App& app, const char* name, const char* help, EdgeArgs* a) {
  CLI::App* cmd = app.add_subcommand(name, help);
  cmd->add_option("sequence", a->sequence, "Sequence folder (calib.txt, image_2/, velodyne/)")
      ->required();
  add_feature_flags(cmd, &a->drive);
  add_selection_flags(cmd, &a->drive);
  return cmd;
}

void register_image_and_pitch(CLI::App& app) {
  auto image = std::make_shared<EdgeArgs>();
  CLI::App* cmd = add_edge_command(app, "image",
                                   "A frame's edge strength with its LiDAR edge "
                                   "samples drawn at the truth (moved by --dy-cm)",
                                   image.get());
  cmd->add_option("--frame", image->frame, "Frame index among the loaded frames")->required();
  cmd->add_option("--out", image->out, "The image (PNG)")->required();
  add_double_flag(
      cmd, "--dy-cm", [image](double v) { image->dy_cm = v; },
      "Move the truth along camera y [cm] (default 0)");
  cmd->callback([image] { run_image(*image); });

  auto pitch = std::make_shared<EdgeArgs>();
  cmd = add_edge_command(app, "pitch",
                         "The turn about camera x and y each kind of edge sample "
                         "prefers at the truth",
                         pitch.get());
  cmd->add_flag("--deskew", pitch->deskew, "De-skew the scans (default: as stored)");
  cmd->callback([pitch] { run_pitch(*pitch); });
}

void register_breakdown_and_gain(CLI::App& app) {
  auto split = std::make_shared<EdgeArgs>();
  CLI::App* cmd = add_edge_command(app, "breakdown",
                                   "Edge alignment of frames [--from, --to) by sample "
                                   "kind and level, at the truth and moved by --dy-cm",
                                   split.get());
  cmd->add_option("--from", split->from, "First frame index")->required();
  cmd->add_option("--to", split->to, "Frame index after the last")->required();
  add_double_flag(
      cmd, "--dy-cm", [split](double v) { split->dy_cm = v; }, "Move the truth along camera y [cm]")
      ->required();
  cmd->callback([split] { run_breakdown(*split); });

  auto gain = std::make_shared<EdgeArgs>();
  cmd = add_edge_command(app, "gain",
                         "Each edge sample's alignment gain from the truth to a "
                         "pose, drawn (green gains, red loses)",
                         gain.get());
  cmd->add_option("--frame", gain->frame, "Frame index among the loaded frames")->required();
  cmd->add_option("--pose", gain->pose, "JSON file with T_cam_lidar (4x4 rows)")->required();
  cmd->add_option("--out", gain->out, "The image (PNG)")->required();
  cmd->add_option("--level", gain->level, "Level of the fields, 0 the coarsest (default 3)");
  cmd->callback([gain] { run_gain(*gain); });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Which edges does the edge alignment align, and where does each kind of edge "
      "sample pull the estimate?",
      "refine_edges"};
  app.require_subcommand(1);
  register_image_and_pitch(app);
  register_breakdown_and_gain(app);
  return run_study(app, argc, argv);
}
