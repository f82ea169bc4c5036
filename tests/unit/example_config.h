#pragma once
// The shipped example configs name the PLUS data as ../../../shared/data (a checkout next to
// shared/). Tests copy an example to a temp file with that prefix replaced by the data folder
// this build found (ECHOSIGHT_DATA_DIR), so they run from a clone anywhere.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

inline std::string example_with_data_dir(const std::string& name) {
  std::ifstream in(std::string(ECHOSIGHT_SOURCE_DIR) + "/systemd/examples/" + name);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const std::string from = "../../../shared/data";
  for (std::size_t p = text.find(from); p != std::string::npos; p = text.find(from, p))
    text.replace(p, from.size(), ECHOSIGHT_DATA_DIR), p += std::string(ECHOSIGHT_DATA_DIR).size();
  const auto out = std::filesystem::temp_directory_path() / ("es_example_" + name);
  std::ofstream(out) << text;
  return out.string();
}
