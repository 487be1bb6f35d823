// Internal to src/io: reading a whole text file.
#pragma once

#include <string>

namespace sculpt {

/// Reads the whole file at `path`; throws IoError "cannot open WHAT 'PATH':
/// reason" (or "cannot read ...") when it cannot.
std::string read_text_file(const std::string& path, const char* what);

/// The lower-case extension of the file name in `path` ("obj"), or "" when it has none.
std::string extension_of(const std::string& path);

}  // namespace sculpt
