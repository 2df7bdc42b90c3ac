/// refine_basin_plot: how do the basins of earlier runs compare? The success curves of the
/// basin CSVs that refine_targets writes (PREFIX_basin.csv), in one plot
/// (docs/refine_basin.png, docs/experiments/refine_targets.md).
///
///   refine_basin_plot OUT.png NAME=CSV...
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "calibformer/core/file_util.h"
#include "calibformer/io/image_io.h"
#include "calibformer/viz/plot.h"

#include "study/flags.h"
#include "study/refine_trials.h"

using namespace calibformer;
using namespace calibformer::study;

namespace {

using Curve = std::pair<std::string, std::vector<double>>;

/// NAME=CSV: the success column of the CSV (one row per basin range; missing rows are 0).
Curve read_curve(const std::string& item) {
  const size_t eq = item.find('=');
  const std::string name = item.substr(0, eq), text = core::read_file(item.substr(eq + 1));
  std::vector<double> success;
  size_t pos = text.find('\n') + 1;  // skip the header
  while (pos < text.size()) {
    const size_t end = text.find('\n', pos);
    const std::string line = text.substr(pos, end - pos);
    success.push_back(std::atof(line.substr(line.rfind(',') + 1).c_str()));
    pos = end + 1;
  }
  success.resize(kBasin.size(), 0.0);
  return {name, success};
}

void write_basin_plot(const std::string& path, const std::vector<Curve>& curves) {
  std::vector<viz::Series> series;
  const cv::Scalar colours[] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}};
  for (size_t c = 0; c < curves.size(); ++c) {
    viz::Series s;
    s.name = curves[c].first;
    for (size_t i = 0; i < kBasin.size(); ++i) {
      s.x.push_back(kBasin[i].t_cm);
      s.y.push_back(100.0 * curves[c].second[i]);
    }
    s.colour_rgb = colours[c % 4];
    series.push_back(s);
  }
  io::write_image_rgb(path, viz::plot_series("success [%] vs initial deviation",
                                             "per-axis bound t [cm], r = t / 10 [deg]", series,
                                             false, cv::Size(900, 420)));
}

}  // namespace

int main(int argc, char** argv) {
  std::string out;
  std::vector<std::string> inputs;
  CLI::App app{"How do the basins of earlier runs compare? Their success curves in one plot",
               "refine_basin_plot"};
  app.add_option("out", out, "The plot (PNG)")->required();
  app.add_option("curves", inputs, "NAME=CSV: a curve's legend and its basin CSV")->required();
  app.callback([&] {
    std::vector<Curve> curves;
    for (const auto& item : inputs) curves.push_back(read_curve(item));
    write_basin_plot(out, curves);
  });
  return run_study(app, argc, argv);
}
