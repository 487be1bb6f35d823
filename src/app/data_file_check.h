// The check of a file argument that may name an installed scene or demo.
//
// CLI::ExistingFile refuses a path that does not exist from the current
// folder; this check first looks the path up in the installed data folder
// (find_data_file, include/sculpt/data_path.h) and hands the command the path
// it found, so `sculpt run demos/cut.toml` works for an installed binary
// anywhere. A path found nowhere is refused as ExistingFile would (exit 2).
#pragma once

#include <sculpt/data_path.h>

#include <CLI/CLI.hpp>

#include <string>

namespace sculpt {

/// A CLI11 transform: an existing file, from the current folder or the
/// installed data folder; the option receives the path that exists.
class ExistingDataFile : public CLI::Validator {
 public:
  ExistingDataFile() {
    name_ = "FILE";
    func_ = [](std::string& path) -> std::string {
      path = find_data_file(path);
      std::string error = CLI::ExistingFile(path);
      if (!error.empty() && !path.empty() && path.front() != '/' && !data_dir().empty()) {
        error += " (nor in " + data_dir() + ")";
      }
      return error;
    };
  }
};

}  // namespace sculpt
