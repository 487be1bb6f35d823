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
// numbers. A frame is captured on the stepping thread (a copy of the arrays
// of the object and connection stores that it reports, reusing its buffers)
// and written by a writer thread, so the steps go on while it is encoded and
// written: one pass over the connections for their fields and the objects',
// the arrays base64-encoded straight from where they are.
#pragma once

#include <sculpt/world.h>

#include <sculpt/writer_thread.h>

#include <cstdint>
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

/// The writer's buffers, reused from frame to frame.
struct VtuScratch {
  std::vector<char> piece;                       ///< the text on its way to the file
  std::vector<std::int32_t> component;           ///< (objects) the piece, -1 fixed
  std::vector<double> strain, load;              ///< (objects) of the most strained / loaded connection
  std::vector<float> tension, cell_strain;       ///< (connections)
};

/// Writes one frame file of `snapshot` to `path` (a .vtu). Throws InputError
/// naming the file when it cannot be written.
void write_vtu(const std::string& path, const VtkSnapshot& snapshot, VtuScratch& scratch);

/// The time series of a run.
class VtkSeries {
 public:
  /// Creates `directory` (and its parents) when missing; throws InputError
  /// when it cannot be made or is not a directory.
  explicit VtkSeries(const std::string& directory);
  VtkSeries(const VtkSeries&) = delete;
  VtkSeries& operator=(const VtkSeries&) = delete;

  /// Captures `world` as the next frame and hands it to the writer thread
  /// (waiting while the previous frame is still being written). Throws
  /// InputError when an earlier frame could not be written.
  void write(const World& world);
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

  std::string m_directory;
  long long m_frames = 0;
  unsigned long long m_last_step = ~0ull;
  std::vector<double> m_times;   // (frames written) simulated time of each, s; the writer's
  VtuScratch m_scratch;          // the writer's buffers
  VtkSnapshot m_pending;         // the frame being written; the writer's until m_writer.wait()
  WriterThread m_writer;         // last: it stops (finishing its job) before the buffers go
};

}  // namespace sculpt
