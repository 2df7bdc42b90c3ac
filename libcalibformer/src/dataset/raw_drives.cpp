#include "calibformer/dataset/raw_drives.h"

#include <algorithm>

#include <c10/util/StringUtil.h>

#include "calibformer/core/error.h"

namespace calibformer::dataset {
namespace fs = std::filesystem;

std::vector<std::string> list_raw_drives(const fs::path& root,
                                         const std::string& date,
                                         const std::vector<std::string>& exclude) {
  const fs::path day = root / date;
  if (!fs::is_directory(day)) {
    throw IoError(c10::str("KITTI raw root '", root.string(), "': no folder '", date, "'"));
  }
  const std::string prefix = date + "_drive_";
  const std::string suffix = "_sync";
  std::vector<std::string> drives;
  for (const auto& entry : fs::directory_iterator(day)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || name.size() != prefix.size() + 4 + suffix.size()) continue;
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    if (name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    const std::string number = name.substr(prefix.size(), 4);
    if (std::find(exclude.begin(), exclude.end(), number) != exclude.end()) continue;
    drives.push_back(prefix + number);
  }
  std::sort(drives.begin(), drives.end());
  return drives;
}

std::vector<std::string> raw_generalisation_drives(const fs::path& root) {
  return list_raw_drives(root, "2011_09_26", {"0067"});
}

}  // namespace calibformer::dataset
