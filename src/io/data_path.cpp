// The installed data folder, found from the binary's own path so that an
// installed tree works wherever it is put (no compiled-in prefix).
#include <sculpt/data_path.h>

#include <filesystem>
#include <system_error>

#ifndef SCULPT_BIN_TO_DATA
#define SCULPT_BIN_TO_DATA "../share/sculpt"
#endif

namespace sculpt {

std::string data_dir() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const std::filesystem::path dir = (exe.parent_path() / SCULPT_BIN_TO_DATA).lexically_normal();
  if (!std::filesystem::is_directory(dir, ec)) return {};
  return dir.string();
}

std::string find_data_file(const std::string& path) {
  if (path.empty() || path.front() == '/') return path;
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) return path;
  const std::string dir = data_dir();
  if (dir.empty()) return path;
  const std::filesystem::path installed = std::filesystem::path(dir) / path;
  if (std::filesystem::is_regular_file(installed, ec)) return installed.string();
  return path;
}

}  // namespace sculpt
