// Whole-file reads for the loaders, with errors that name the file. Only
// regular files are read, up to a size bound: /dev/zero would never end and a
// FIFO would block the run.
#include "text_file.h"

#include <sculpt/errors.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sculpt {

namespace {

std::string file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

std::string mib(std::size_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

}  // namespace

std::string read_input_file(const std::string& path, const char* what, std::size_t max_bytes) {
  const std::string where = std::string(what) + " '" + path + "'";
  // O_NONBLOCK: opening a FIFO for reading would wait for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open " + where + ": " + std::strerror(errno));
  struct stat st{};
  if (::fstat(fd, &st) != 0) {
    const int e = errno;
    ::close(fd);
    throw IoError("cannot open " + where + ": " + std::strerror(e));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw IoError("cannot open " + where + ": it is " + file_kind(st.st_mode) +
                     ", not a regular file (sculpt reads regular files only)");
  }
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw InputError("cannot open " + where + ": it is " + mib(static_cast<std::size_t>(st.st_size)) +
                     ", more than the " + mib(max_bytes) + " this reader accepts");
  }
  std::string data;
  data.reserve(static_cast<std::size_t>(st.st_size));
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw IoError("cannot read " + where + ": " + std::strerror(e));
    }
    if (n == 0) break;
    data.append(buffer, static_cast<std::size_t>(n));
    if (data.size() > max_bytes) {  // the file grew while it was read
      ::close(fd);
      throw InputError("cannot read " + where + ": it is more than the " + mib(max_bytes) +
                       " this reader accepts");
    }
  }
  ::close(fd);
  return data;
}

std::string read_text_file(const std::string& path, const char* what) {
  return read_input_file(path, what, kMaxTextFileBytes);
}

std::string extension_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  std::string ext = path.substr(dot + 1);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

}  // namespace sculpt
