/// `calibformer tables`: the paper's Tables I-IV from the evaluations of a reproduction.
#include <cstdio>
#include <memory>
#include <string>

#include "calibformer/core/file_util.h"
#include "calibformer/eval/paper_tables.h"

#include "commands.h"

namespace calibformer::cli {
namespace {

struct TablesArgs {
  std::string eval_dir, out;
};

void run_tables(const TablesArgs& a) {
  const eval::PaperTables tables = eval::paper_tables_markdown(a.eval_dir);
  core::write_file_atomic(a.out, tables.markdown);
  const size_t total = tables.measured.size() + tables.missing.size();
  std::fprintf(stderr, "tables: %zu of %zu evaluations read from %s, written to %s\n",
               tables.measured.size(), total, a.eval_dir.c_str(), a.out.c_str());
  if (!tables.missing.empty()) {
    std::string names;
    for (const auto& n : tables.missing) names += " " + n;
    std::fprintf(stderr, "tables: not measured (their rows say so):%s\n", names.c_str());
  }
}

}  // namespace

void register_tables(CLI::App& app) {
  auto a = std::make_shared<TablesArgs>();
  CLI::App* cmd = app.add_subcommand(
      "tables",
      "Write the paper's Tables I-IV (its rows next to ours) from the evaluations of "
      "scripts/reproduce_paper.sh");
  cmd->add_option("--eval-dir", a->eval_dir,
                  "Folder with one eval folder per row (table1_dev05, ablation_wo_swin, ...)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--out", a->out, "Markdown file to write (atomically)")->required();
  cmd->callback([a] { run_tables(*a); });
}

}  // namespace calibformer::cli
