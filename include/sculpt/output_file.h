// Output files that never clobber and never fail silently: the one way every
// writer of sculpt (PNG frames and shots, state files, mesh and point exports,
// CSV state, key records) puts bytes on disk.
//
// A regular file, or a name that does not exist yet, is written through a
// temporary file beside it (NAME.tmp.PID.N), flushed, synced and closed, each
// step checked, then renamed into place: a failed write leaves the previous
// file as it was and removes the partial one. rename() would replace a device
// node or a FIFO with a regular file, so a character device or a FIFO is
// written directly (what `--save /dev/null` or a named pipe means); a
// directory, a block device or a socket is refused. A symbolic link is
// followed: its target is replaced and the link kept.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace sculpt {

/// Plain words for the errno of a failed write or open, such as "the disk is
/// full (no space left on device)" or "permission denied".
std::string write_failure_reason(int error);

/// Whether commit() syncs the file to disk before the rename.
enum class OutputSync {
  kSync,    ///< fsync: after a crash of the system the name points at the whole file (state files, exports)
  kNoSync,  ///< no fsync: renamed once complete, so a crash of sculpt leaves no partial file, but a crash
            ///< of the system may lose the file's last data (the frames of a series: --vtk)
};

/// One output file being written. Not copyable; not thread-safe (one writer).
class OutputFile {
 public:
  /// Opens the output for `path`; `what` names it in messages ("state file").
  /// Throws InputError "cannot write WHAT 'PATH': reason".
  OutputFile(const std::string& path, std::string what, OutputSync sync = OutputSync::kSync);
  /// Removes the temporary file unless commit() succeeded.
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  /// Appends `bytes`; the first failure is kept for commit()'s message.
  void write(std::string_view bytes);
  /// Writes `bytes` at byte `offset` of the file (pwrite), for a file whose
  /// parts are made in parallel: safe to call from several threads at once,
  /// for parts that do not overlap; not to be mixed with write() or print(),
  /// and not for a direct() output (a device or FIFO has no offsets: use
  /// write()). The first failure is kept for commit()'s message.
  void write_at(std::uint64_t offset, std::string_view bytes);
  /// Appends printf-formatted text, as write().
  void print(const char* format, ...) __attribute__((format(printf, 2, 3)));
  /// True once a write has failed.
  bool failed() const { return m_error != 0 || m_error_at.load() != 0; }
  /// True when the bytes go straight to the target (a character device or FIFO).
  bool direct() const { return m_direct; }

  /// Flushes, syncs (regular files, unless OutputSync::kNoSync), closes, checking each, then renames the
  /// temporary file onto the target. Throws InputError naming the file and
  /// what failed (disk full, permission, ...); the partial file is removed.
  void commit();

 private:
  [[noreturn]] void fail(const std::string& reason);
  void discard();

  std::string m_path;     // the target as given (for messages)
  std::string m_target;   // the file to replace (a symbolic link's target)
  std::string m_temp;     // the temporary file; empty when direct
  std::string m_what;
  std::FILE* m_file = nullptr;
  bool m_direct = false;
  bool m_sync = true;
  int m_error = 0;        // errno of the first failed write
  std::atomic<int> m_error_at{0};  // errno of the first failed write_at
};

/// Writes `bytes` to `path` through an OutputFile. Throws InputError.
void write_output_file(const std::string& path, std::string_view bytes, const std::string& what,
                       OutputSync sync = OutputSync::kSync);

}  // namespace sculpt
