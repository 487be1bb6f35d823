// Output files (include/sculpt/output_file.h): temporary file and rename for
// regular files and new names, direct writes for devices and FIFOs, every
// step checked, and reasons in plain words.
#include <sculpt/errors.h>
#include <sculpt/output_file.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdarg>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>

namespace sculpt {

std::string write_failure_reason(int error) {
  switch (error) {
    case ENOSPC: return "the disk is full (no space left on device)";
#ifdef EDQUOT
    case EDQUOT: return "the disk quota is used up";
#endif
    case EACCES:
    case EPERM: return "permission denied";
    case EROFS: return "the file system is read-only";
    case ENOENT: return "the directory does not exist";
    case ENOTDIR: return "a part of the path is not a directory";
    case EISDIR: return "it is a directory";
    case EIO: return "input/output error (the disk or device failed)";
    case EFBIG: return "the file is too large for the file system";
    case ENAMETOOLONG: return "the file name is too long";
    case EPIPE: return "the reader of the pipe went away";
    default: return std::strerror(error);
  }
}

namespace {

std::atomic<unsigned> g_temp_counter{0};

}  // namespace

OutputFile::OutputFile(const std::string& path, std::string what, OutputSync sync)
    : m_path(path), m_target(path), m_what(std::move(what)), m_sync(sync == OutputSync::kSync) {
  if (path.empty()) fail("the file name is empty");
  struct stat st{};
  bool exists = ::lstat(path.c_str(), &st) == 0;
  if (exists && S_ISLNK(st.st_mode)) {
    // Follow the link: replace its target and keep the link.
    std::error_code ec;
    const std::filesystem::path resolved = std::filesystem::canonical(path, ec);
    if (ec) fail("it is a symbolic link to a missing file");
    m_target = resolved.string();
    exists = ::stat(m_target.c_str(), &st) == 0;
  }
  if (exists) {
    if (S_ISDIR(st.st_mode)) fail("it is a directory");
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
      // rename() would put a regular file in place of the device node or
      // pipe: write to it directly instead.
      const int fd = ::open(m_target.c_str(), O_WRONLY | O_CLOEXEC);
      if (fd < 0) fail(write_failure_reason(errno));
      m_file = ::fdopen(fd, "wb");
      if (m_file == nullptr) {
        const int e = errno;
        ::close(fd);
        fail(write_failure_reason(e));
      }
      m_direct = true;
      return;
    }
    if (!S_ISREG(st.st_mode)) fail("it is not a regular file, a character device or a FIFO (refusing to replace it)");
    if (::access(m_target.c_str(), W_OK) != 0) fail(write_failure_reason(errno) + " (the file is not writable)");
  }
  // A temporary file beside the target, so the rename stays on one file system.
  for (int attempt = 0;; ++attempt) {
    m_temp = m_target + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(g_temp_counter++);
    const int fd = ::open(m_temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      if (exists) (void)::fchmod(fd, st.st_mode & 07777);  // keep the replaced file's permissions
      m_file = ::fdopen(fd, "wb");
      if (m_file == nullptr) {
        const int e = errno;
        ::close(fd);
        ::unlink(m_temp.c_str());
        m_temp.clear();
        fail(write_failure_reason(e));
      }
      return;
    }
    const int e = errno;
    if (e != EEXIST || attempt > 100) {
      m_temp.clear();
      fail(write_failure_reason(e));
    }
  }
}

OutputFile::~OutputFile() { discard(); }

void OutputFile::discard() {
  if (m_file != nullptr) {
    std::fclose(m_file);
    m_file = nullptr;
  }
  if (!m_temp.empty()) {
    ::unlink(m_temp.c_str());
    m_temp.clear();
  }
}

void OutputFile::fail(const std::string& reason) {
  const bool replacing = !m_direct && !m_temp.empty() && ::access(m_target.c_str(), F_OK) == 0;
  discard();
  std::string message = "cannot write " + m_what + " '" + m_path + "': " + reason;
  if (replacing) message += "; the previous file is unchanged";
  throw IoError(message);
}

void OutputFile::write(std::string_view bytes) {
  if (m_error != 0 || m_file == nullptr || bytes.empty()) return;
  if (std::fwrite(bytes.data(), 1, bytes.size(), m_file) != bytes.size()) m_error = errno != 0 ? errno : EIO;
}

void OutputFile::write_at(std::uint64_t offset, std::string_view bytes) {
  if (m_file == nullptr || m_direct || m_error_at.load(std::memory_order_relaxed) != 0) return;
  const int fd = ::fileno(m_file);
  while (!bytes.empty()) {
    const ssize_t n = ::pwrite(fd, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      int expected = 0;
      m_error_at.compare_exchange_strong(expected, n < 0 && errno != 0 ? errno : EIO);
      return;
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
    offset += static_cast<std::uint64_t>(n);
  }
}

void OutputFile::print(const char* format, ...) {
  if (m_error != 0 || m_file == nullptr) return;
  std::va_list args;
  va_start(args, format);
  const int n = std::vfprintf(m_file, format, args);
  va_end(args);
  if (n < 0) m_error = errno != 0 ? errno : EIO;
}

void OutputFile::commit() {
  if (m_file == nullptr) fail("the file was already closed");
  errno = 0;
  if (m_error == 0) m_error = m_error_at.load();
  if (m_error == 0 && std::fflush(m_file) != 0) m_error = errno != 0 ? errno : EIO;
  // fsync before the rename: the new name never points at unwritten data.
  if (m_error == 0 && !m_direct && m_sync && ::fsync(::fileno(m_file)) != 0) m_error = errno;
  const int closed = std::fclose(m_file);
  m_file = nullptr;
  if (closed != 0 && m_error == 0) m_error = errno != 0 ? errno : EIO;
  if (m_error != 0) fail(write_failure_reason(m_error));
  if (!m_direct) {
    if (std::rename(m_temp.c_str(), m_target.c_str()) != 0) fail(write_failure_reason(errno));
    m_temp.clear();
  }
}

void write_output_file(const std::string& path, std::string_view bytes, const std::string& what, OutputSync sync) {
  OutputFile out(path, what, sync);
  out.write(bytes);
  out.commit();
}

}  // namespace sculpt
