#pragma once
/// @file Drives of a KITTI raw root (`DATE/DATE_drive_XXXX_sync`).
#include <filesystem>
#include <string>
#include <vector>

namespace calibformer::dataset {

/// Drive names "DATE_drive_XXXX" found under root/DATE, sorted, without those in `exclude`
/// (four-digit drive numbers, e.g. "0067").
/// @throws IoError when root/DATE is not a folder.
std::vector<std::string> list_raw_drives(const std::filesystem::path& root,
                                         const std::string& date,
                                         const std::vector<std::string>& exclude = {});

/// The paper's generalisation test (Table IV): the 2011_09_26 drives except 0067, which is
/// odometry sequence 03 (a training sequence).
std::vector<std::string> raw_generalisation_drives(const std::filesystem::path& root);

}  // namespace calibformer::dataset
