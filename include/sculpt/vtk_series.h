// ParaView output (`sculpt run --vtk DIR`): a time series of VTK XML files,
// DIR/run.pvd (the collection, with each frame's simulated time) and
// DIR/frame_NNNNNN.vtu (an UnstructuredGrid per frame). The objects are its
// points, with velocity, radius, material, fixed, component, strain and load;
// the connections are its cells, as lines, with their tension, strain and
// kind. docs/analysis.md says how to look at them in ParaView.
//
// Arrays are written in the XML format's inline binary encoding (base64 of
// the little-endian bytes), so a file is well-formed XML that any XML parser
// reads, while writing it costs a copy rather than printing millions of
// numbers. With a pool of two or more threads, a frame is made at its step
// on the run's worker pool, every thread of the run working on it (the pass
// over the connections in fixed chunks, the pieces labelled beside the
// objects' fields, each array base64-encoded in pieces of a multiple of 3
// bytes, each piece written to its place in the file as soon as it is made),
// and a writer thread only renames the file into place, rewrites run.pvd and
// opens the next frame's file while the run steps on.
// With one thread, the frame is captured (a copy of the arrays it reports)
// and the writer thread makes and writes it, on a core the run does not use.
// Both give the same bytes.
#pragma once

#include <sculpt/world.h>

#include <sculpt/output_file.h>
#include <sculpt/worker_pool.h>
#include <sculpt/writer_thread.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace sculpt {

/// What a frame file holds: the arrays of a world at one step that a frame
/// reports, in a World so that the world's functions (label_components)
/// apply. Only these are filled: objects' position, velocity, radius, fixed
/// and material; connections' a, b, rest_length, stiffness, tolerance and
/// kind; time and step_count. The rest is left empty.
struct VtkSnapshot {
  World world;
};

/// Copies what a frame needs from `world` into `out`, reusing its buffers.
void capture_vtk_snapshot(const World& world, VtkSnapshot& out);

/// The buffers of a frame's text, reused from frame to frame (they only grow,
/// so once they have a frame's size no frame allocates).
struct VtuScratch {
  std::vector<char> text;                        ///< the frame file's text (text_size of it used)
  std::size_t text_size = 0;
  std::string tags;                              ///< the XML between the arrays, before it goes into text
  std::vector<Index> parent;                     ///< (objects) union-find of the pieces
  std::vector<std::int32_t> component;           ///< (objects) the piece, -1 fixed
  std::vector<std::int32_t> material;            ///< (objects)
  std::vector<float> strain, load;               ///< (objects) of the most strained / loaded connection
  std::vector<double> fold_strain, fold_load;    ///< (objects) the same, folded in double
  std::vector<double> measure_strain, measure_load;  ///< (connections) in double, for the objects' fold
  std::vector<float> tension, cell_strain;       ///< (connections) as written
  std::vector<std::int32_t> connectivity, offsets;  ///< (2 per connection, 1 per connection)
  std::vector<std::uint8_t> types;               ///< (connections) VTK_LINE
  std::size_t cells_made = 0;                    ///< offsets and types hold this many (they only grow)
  struct Segment {                               ///< tags, then an array's encoded bytes
    std::size_t tags_at, tags_size, text_at;     ///< the tags in `tags`, where they go in `text`
    const unsigned char* data;                   ///< the array's bytes (after its UInt64 byte count)
    std::uint64_t bytes;
    bool array;                                  ///< false: tags only (the closing ones)
  };
  std::vector<Segment> segments;
  struct Piece {                                 ///< one task of the encoding: segment, stream bytes [from, to)
    std::size_t segment, from, to;
  };
  std::vector<Piece> pieces;
};

/// Makes the text of the frame file of `world` in scratch.text (the
/// first scratch.text_size characters), on `pool` when it has two threads or
/// more (null: on this thread). The text is the same for any pool. With a
/// `file` (opened, nothing written yet), the text goes to it too: each part
/// by OutputFile::write_at as soon as it is made, or all at the end for a
/// device or FIFO; the caller commits it.
void make_vtu_text(const World& world, VtuScratch& scratch, WorkerPool* pool, OutputFile* file = nullptr);

/// Writes one frame file of `world` to `path` (a .vtu). Throws InputError
/// naming the file when it cannot be written.
void write_vtu(const std::string& path, const World& world, VtuScratch& scratch, WorkerPool* pool = nullptr);

/// The time series of a run.
class VtkSeries {
 public:
  /// Creates `directory` (and its parents) when missing; throws InputError
  /// when it cannot be made or is not a directory.
  explicit VtkSeries(const std::string& directory);
  VtkSeries(const VtkSeries&) = delete;
  VtkSeries& operator=(const VtkSeries&) = delete;

  /// Makes `world`'s frame (waiting while the previous frame is still being
  /// written): its text on `pool` when the pool has two threads or more,
  /// then written by the writer thread; with a pool of one thread or none, a
  /// copy of the arrays it reports, made into text and written by the writer
  /// thread. `pool` is idle (between steps) and used only during the call.
  /// Throws InputError when an earlier frame could not be written.
  void write(const World& world, WorkerPool* pool = nullptr);
  /// Waits until every frame is on disk and run.pvd lists it; throws InputError on a failure.
  void finish();
  /// Frames handed over so far.
  long long frames() const { return m_frames; }
  /// World step count of the last frame handed over (~0 before the first).
  unsigned long long last_step() const { return m_last_step; }
  /// The directory.
  const std::string& directory() const { return m_directory; }
  /// Path of the collection file, DIR/run.pvd.
  std::string collection_path() const;
  /// Path of frame n, DIR/frame_NNNNNN.vtu.
  std::string frame_path(long long n) const;

 private:
  void write_collection();
  void finish_frame(long long number);  // the writer's: frame `number` renamed into place, run.pvd, the next file

  std::string m_directory;
  long long m_frames = 0;
  unsigned long long m_last_step = ~0ull;
  std::vector<double> m_times;   // (frames written) simulated time of each, s; the writer's
  VtuScratch m_scratch;          // the frame's text; the writer's until m_writer.wait()
  VtkSnapshot m_pending;         // the captured frame (one thread); the writer's until m_writer.wait()
  std::optional<OutputFile> m_file;  // the next frame's file, opened ahead by the writer; the writer's until m_writer.wait()
  WriterThread m_writer;         // last: it stops (finishing its job) before the buffers go
};

}  // namespace sculpt
