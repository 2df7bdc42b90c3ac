#pragma once
/// @file tables.md: the paper's Tables I-IV in its layout, the paper's rows next to the rows a
/// reproduction measured (scripts/reproduce_paper.sh; docs/evaluation.md "Reproducing the
/// paper's tables").
#include <filesystem>
#include <string>
#include <vector>

namespace calibformer::eval {

/// The evaluation folders the tables read, as scripts/reproduce_paper.sh names them under its
/// eval folder: each holds the metrics.json of one `calibformer eval`.
const std::vector<std::string>& paper_table_eval_names();

struct PaperTables {
  std::string markdown;
  std::vector<std::string> measured;  ///< eval folders whose metrics.json was read
  std::vector<std::string> missing;   ///< eval folders without a metrics.json ("not measured")
};

/// Builds tables.md from `eval_dir`/<name>/metrics.json for every name of
/// paper_table_eval_names(). A folder without metrics.json gives "not measured" rows.
/// @throws IoError when a metrics.json exists but cannot be read.
/// @throws FormatError naming the file and field when a metrics.json is not valid JSON, lacks a
///         number the tables need, or was measured at another deviation range (or, for
///         Table IV, another preset) than its table's.
PaperTables paper_tables_markdown(const std::filesystem::path& eval_dir);

}  // namespace calibformer::eval
