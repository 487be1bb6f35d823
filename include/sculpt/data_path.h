// Where the scenes and demos are for an installed binary.
//
// `cmake --install` puts the binary in PREFIX/bin and assets/scenes,
// assets/demos in PREFIX/share/sculpt; the binary finds that folder from its
// own path (/proc/self/exe), so an installed tree can be moved as a whole.
// A relative path that names no file from the current folder is looked up
// there: `sculpt run demos/cut.toml` works from anywhere (the command line
// checks its file arguments with ExistingDataFile, src/app/data_file_check.h).
#pragma once

#include <string>

namespace sculpt {

/// The installed data folder (`<folder of the binary>/../share/sculpt`), or ""
/// when the binary's own path cannot be read or the folder does not exist.
std::string data_dir();

/// `path` when it is absolute, empty or names an existing file; otherwise
/// `data_dir()/path` when that file exists; otherwise `path` unchanged (so
/// the error that follows names what the user typed).
std::string find_data_file(const std::string& path);

}  // namespace sculpt
