// Internal to src/io: reading whole input files, bounded, from regular files only.
#pragma once

#include <cstddef>
#include <string>

namespace sculpt {

/// Largest text input (scene, sphere file, key script) read, bytes.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t(1) << 30;

/// Reads the whole regular file at `path`, at most `max_bytes`. Throws
/// InputError "cannot open WHAT 'PATH': reason" when it cannot be opened, is
/// not a regular file (a device such as /dev/zero, a FIFO, a directory), or
/// is larger than `max_bytes`. A FIFO is refused without blocking.
std::string read_input_file(const std::string& path, const char* what, std::size_t max_bytes);

/// read_input_file with the text bound kMaxTextFileBytes.
std::string read_text_file(const std::string& path, const char* what);

/// The lower-case extension of the file name in `path` ("obj"), or "" when it has none.
std::string extension_of(const std::string& path);

}  // namespace sculpt
