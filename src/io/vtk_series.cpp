// VTK XML time series of a run (include/sculpt/vtk_series.h; the format is
// VTK's "XML File Formats": UnstructuredGrid, inline binary DataArrays).
#include <sculpt/vtk_series.h>

#include <sculpt/run_fields.h>
#include <sculpt/errors.h>
#include <sculpt/output_file.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <system_error>

#include <sys/mman.h>
#include <unistd.h>

namespace sculpt {
namespace {

constexpr const char* kByteOrder = std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian";
constexpr std::uint8_t kVtkLine = 3;  // VTK_LINE

// The two base64 characters of each 12-bit value.
struct Base64Pairs {
  char c[4096][2];
  constexpr Base64Pairs() : c() {
    constexpr char d[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int v = 0; v < 4096; ++v) {
      c[v][0] = d[v >> 6];
      c[v][1] = d[v & 63];
    }
  }
};
constexpr Base64Pairs kBase64Pairs{};

// Base64 of `n` bytes (a multiple of 3) from `in` to `out` (4 n / 3 characters).
void encode_groups(const unsigned char* in, std::size_t n, char* out) {
  std::size_t i = 0;
  // Six bytes (four 12-bit values) at a time, read as one 8-byte word.
  for (; i + 8 <= n; i += 6, out += 8) {
    std::uint64_t w;
    std::memcpy(&w, in + i, 8);
    if constexpr (std::endian::native == std::endian::little) w = __builtin_bswap64(w);
    std::memcpy(out, kBase64Pairs.c[(w >> 52) & 4095], 2);
    std::memcpy(out + 2, kBase64Pairs.c[(w >> 40) & 4095], 2);
    std::memcpy(out + 4, kBase64Pairs.c[(w >> 28) & 4095], 2);
    std::memcpy(out + 6, kBase64Pairs.c[(w >> 16) & 4095], 2);
  }
  for (; i < n; i += 3, out += 4) {
    const std::uint32_t v = (std::uint32_t(in[i]) << 16) | (std::uint32_t(in[i + 1]) << 8) | in[i + 2];
    std::memcpy(out, kBase64Pairs.c[v >> 12], 2);
    std::memcpy(out + 2, kBase64Pairs.c[v & 4095], 2);
  }
}

// Base64 (RFC 4648, with padding) of the last 1 or 2 bytes of a stream.
void encode_tail(const unsigned char* in, std::size_t n, char* out) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const std::uint32_t v = (std::uint32_t(in[0]) << 16) | (n > 1 ? std::uint32_t(in[1]) << 8 : 0u);
  out[0] = kDigits[v >> 18];
  out[1] = kDigits[(v >> 12) & 63];
  out[2] = n > 1 ? kDigits[(v >> 6) & 63] : '=';
  out[3] = '=';
}

// A DataArray's encoded stream is its UInt64 byte count, then its bytes.
constexpr std::size_t kCountBytes = sizeof(std::uint64_t);
std::size_t base64_size(std::size_t bytes) { return (bytes + 2) / 3 * 4; }

// Encodes bytes [from, to) of segment `s`'s stream (from a multiple of 3; to
// the stream's end unless a multiple of 3) at `out`, where their characters go.
void encode_piece(const VtuScratch::Segment& s, std::size_t from, std::size_t to, char* out) {
  unsigned char count[kCountBytes];
  std::memcpy(count, &s.bytes, kCountBytes);
  const auto byte = [&](std::size_t k) { return k < kCountBytes ? count[k] : s.data[k - kCountBytes]; };
  std::size_t k = from;
  for (; k < to && k < kCountBytes; k += 3, out += 4) {  // the groups that hold count bytes
    const unsigned char g[3] = {byte(k), k + 1 < to ? byte(k + 1) : std::uint8_t{0}, k + 2 < to ? byte(k + 2) : std::uint8_t{0}};
    if (k + 3 <= to) encode_groups(g, 3, out); else encode_tail(g, to - k, out);
  }
  if (k >= to) return;
  const std::size_t whole = (to - k) / 3 * 3;
  encode_groups(s.data + (k - kCountBytes), whole, out);
  k += whole;
  out += whole / 3 * 4;
  if (k < to) encode_tail(s.data + (k - kCountBytes), to - k, out);
}

template <typename T>
constexpr const char* vtk_type() {
  if constexpr (std::is_same_v<T, double>) return "Float64";
  if constexpr (std::is_same_v<T, float>) return "Float32";
  if constexpr (std::is_same_v<T, std::int32_t>) return "Int32";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "UInt8";
}

// The layout of a frame's text: the XML tags, each followed by an array of
// VTK's uncompressed inline binary layout (the UInt64 byte count and the
// values, base64-encoded together), recorded as segments, so that the
// characters of every array have their place before any is encoded.
class VtuLayout {
 public:
  explicit VtuLayout(VtuScratch& s) : m_s(s) {
    m_s.tags.clear();
    m_s.segments.clear();
  }
  void text(const char* t) { m_s.tags += t; }
  template <typename T>
  void array(const char* name, const T* values, std::size_t count, int components = 1) {
    char head[160];
    std::snprintf(head, sizeof head, "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"binary\">\n          ",
                  vtk_type<T>(), name, components);
    m_s.tags += head;
    close_segment(reinterpret_cast<const unsigned char*>(values), count * components * sizeof(T), true);
    m_s.tags += "\n        </DataArray>\n";
  }
  /// Ends the layout: the text's size.
  std::size_t finish() {
    close_segment(nullptr, 0, false);
    return m_text_at;
  }

 private:
  void close_segment(const unsigned char* data, std::uint64_t bytes, bool array) {
    const VtuScratch::Segment g{m_tags_at, m_s.tags.size() - m_tags_at, m_text_at, data, bytes, array};
    m_s.segments.push_back(g);
    m_text_at += g.tags_size + (array ? base64_size(kCountBytes + bytes) : 0);
    m_tags_at = m_s.tags.size();
  }

  VtuScratch& m_s;
  std::size_t m_tags_at = 0, m_text_at = 0;
};

// Calls task(t) for t in [0, count): on the pool's threads when it has two or
// more, else here, one after another.
template <class Task>
void run_tasks(WorkerPool* pool, int count, const Task& task) {
  if (pool != nullptr && pool->thread_count() > 1) {
    pool->run(count, task);
  } else {
    for (int t = 0; t < count; ++t) task(t);
  }
}

constexpr std::size_t kConnectionChunk = 8192;   // connections a task of the pass measures
constexpr std::size_t kPieceBytes = 3 * 65536;   // stream bytes a task encodes (a multiple of 3)

// Creates `dir` (with its parents) unless it is a directory already.
void make_directory(const std::string& dir) {
  namespace fs = std::filesystem;
  if (dir.empty()) throw InputError("--vtk: the directory is an empty path");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) {
    throw IoError("cannot write the VTK series to '" + dir + "': " +
                     (ec ? ec.message() : std::string("it exists and is not a directory")));
  }
}

// Makes room for `n` values in `v`. A new buffer has its pages mapped in one
// call (MADV_POPULATE_WRITE, Linux 5.14 and later; elsewhere the pages fault
// in as they are first written): on a virtual machine a page fault costs
// some 15 us, so the first frame's 10 MB copy took 30 to 40 ms one 4 KB page
// at a time, and takes 1 to 2 ms so.
template <typename T>
void reserve_mapped(std::vector<T>& v, std::size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
#ifdef MADV_POPULATE_WRITE
  const std::uintptr_t page = static_cast<std::uintptr_t>(::sysconf(_SC_PAGESIZE));
  const std::uintptr_t from = (reinterpret_cast<std::uintptr_t>(v.data()) + page - 1) & ~(page - 1);
  const std::uintptr_t to = (reinterpret_cast<std::uintptr_t>(v.data() + n)) & ~(page - 1);
  if (to > from) ::madvise(reinterpret_cast<void*>(from), to - from, MADV_POPULATE_WRITE);  // a failure only costs the faults
#endif
}

// Grows `v` to at least `n` values, never shrinking, with 50% headroom when
// it must grow (as the step's buffers: contacts come and go), so the frames
// after warm-up allocate nothing.
template <typename T>
void grow(std::vector<T>& v, std::size_t n) {
  if (v.size() >= n) return;
  if (v.capacity() < n) reserve_mapped(v, n + n / 2);
  v.resize(n);
}

// dst = src, into a buffer made with reserve_mapped.
template <typename T>
void copy_mapped(std::vector<T>& dst, const std::vector<T>& src) {
  reserve_mapped(dst, src.size());
  dst = src;
}

}  // namespace

void capture_vtk_snapshot(const World& world, VtkSnapshot& out) {
  // Into the buffers of the last frame when they are large enough.
  const ObjectStore& o = world.objects;
  ObjectStore& so = out.world.objects;
  copy_mapped(so.position, o.position);
  copy_mapped(so.velocity, o.velocity);
  copy_mapped(so.radius, o.radius);
  copy_mapped(so.fixed, o.fixed);
  copy_mapped(so.material, o.material);
  const ConnectionStore& c = world.connections;
  ConnectionStore& sc = out.world.connections;
  copy_mapped(sc.a, c.a);
  copy_mapped(sc.b, c.b);
  copy_mapped(sc.rest_length, c.rest_length);
  copy_mapped(sc.stiffness, c.stiffness);
  copy_mapped(sc.tolerance, c.tolerance);
  copy_mapped(sc.kind, c.kind);
  out.world.time = world.time;
  out.world.step_count = world.step_count;
}

void make_vtu_text(const World& w, VtuScratch& s, WorkerPool* pool, OutputFile* file) {
  const ObjectStore& o = w.objects;
  const ConnectionStore& c = w.connections;
  const std::size_t n = o.size(), m = c.size();
  // Connectivity and offsets are Int32: the offset of the last cell is 2 m.
  constexpr std::size_t kInt32Max = 2147483647;
  if (2 * m > kInt32Max || n > kInt32Max) {
    throw InputError("--vtk: a frame holds at most " + std::to_string(kInt32Max / 2) + " connections and " +
                     std::to_string(kInt32Max) + " objects (VTK's Int32 cells); this world has " + std::to_string(m) +
                     " connections and " + std::to_string(n) + " objects");
  }
  grow(s.component, n);
  grow(s.material, n);
  grow(s.strain, n);
  grow(s.load, n);
  grow(s.fold_strain, n);
  grow(s.fold_load, n);
  grow(s.measure_strain, m);
  grow(s.measure_load, m);
  grow(s.tension, m);
  grow(s.cell_strain, m);
  grow(s.connectivity, 2 * m);
  grow(s.offsets, m);
  grow(s.types, m);

  // The cells' offsets and types depend only on their count: made once.
  for (std::size_t k = s.cells_made; k < m; ++k) {
    s.offsets[k] = static_cast<std::int32_t>(2 * k + 2);
    s.types[k] = kVtkLine;
  }
  s.cells_made = std::max(s.cells_made, m);
  // The pass over the connections, in fixed chunks: each one's tension and
  // strain, what its objects fold, its cell.
  run_tasks(pool, static_cast<int>((m + kConnectionChunk - 1) / kConnectionChunk), [&](int t) {
    const std::size_t from = static_cast<std::size_t>(t) * kConnectionChunk, to = std::min(m, from + kConnectionChunk);
    for (std::size_t k = from; k < to; ++k) {
      const Index i = c.a[k], j = c.b[k];
      const ConnectionMeasure f =
          measure_connection((o.position[j] - o.position[i]).norm(), c.rest_length[k], c.stiffness[k], c.tolerance[k]);
      s.tension[k] = static_cast<float>(f.tension);
      s.cell_strain[k] = static_cast<float>(f.strain);
      s.measure_strain[k] = f.strain;
      s.measure_load[k] = f.load;
      s.connectivity[2 * k] = static_cast<std::int32_t>(i);
      s.connectivity[2 * k + 1] = static_cast<std::int32_t>(j);
    }
  });
  // Two tasks side by side: the pieces; the objects' fields, folded in
  // connection order (as one thread would).
  run_tasks(pool, 2, [&](int t) {
    if (t == 0) {
      label_components(w, s.component, s.parent);
      return;
    }
    std::fill_n(s.fold_strain.begin(), n, 0.0);
    std::fill_n(s.fold_load.begin(), n, 0.0);
    for (std::size_t k = 0; k < m; ++k) {
      const ConnectionMeasure f{s.measure_strain[k], 0.0, s.measure_load[k]};
      fold_object_fields(f, s.fold_strain[c.a[k]], s.fold_load[c.a[k]]);
      fold_object_fields(f, s.fold_strain[c.b[k]], s.fold_load[c.b[k]]);
    }
    for (std::size_t i = 0; i < n; ++i) {
      s.strain[i] = static_cast<float>(s.fold_strain[i]);
      s.load[i] = static_cast<float>(s.fold_load[i]);
      s.material[i] = static_cast<std::int32_t>(o.material[i]);
    }
  });

  VtuLayout b(s);
  char head[512];
  std::snprintf(head, sizeof head,
                "<?xml version=\"1.0\"?>\n"
                "<!-- sculpt run: step %llu, t = %.17g s -->\n"
                "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"%s\" header_type=\"UInt64\">\n"
                "  <UnstructuredGrid>\n"
                "    <FieldData>\n"
                "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">%.17g</DataArray>\n"
                "      <DataArray type=\"Int64\" Name=\"step\" NumberOfTuples=\"1\" format=\"ascii\">%llu</DataArray>\n"
                "    </FieldData>\n"
                "    <Piece NumberOfPoints=\"%zu\" NumberOfCells=\"%zu\">\n",
                static_cast<unsigned long long>(w.step_count), w.time, kByteOrder, w.time,
                static_cast<unsigned long long>(w.step_count), n, m);
  b.text(head);
  b.text("      <PointData Scalars=\"material\" Vectors=\"velocity\">\n");
  b.array("velocity", o.velocity.empty() ? nullptr : o.velocity[0].data(), n, 3);
  b.array("radius", o.radius.data(), n);
  b.array("material", s.material.data(), n);
  b.array("fixed", o.fixed.data(), n);
  b.array("component", s.component.data(), n);
  b.array("strain", s.strain.data(), n);
  b.array("load", s.load.data(), n);
  b.text("      </PointData>\n      <CellData Scalars=\"tension\">\n");
  b.array("tension", s.tension.data(), m);
  b.array("strain", s.cell_strain.data(), m);
  static_assert(sizeof(ConnectionKind) == 1);
  b.array("kind", reinterpret_cast<const std::uint8_t*>(c.kind.data()), m);
  b.text("      </CellData>\n      <Points>\n");
  b.array("position", o.position.empty() ? nullptr : o.position[0].data(), n, 3);
  b.text("      </Points>\n      <Cells>\n");
  b.array("connectivity", s.connectivity.data(), 2 * m);
  b.array("offsets", s.offsets.data(), m);
  b.array("types", s.types.data(), m);
  b.text("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
  s.text_size = b.finish();
  grow(s.text, s.text_size);

  // The tags here; the arrays' characters in pieces of a multiple of 3
  // stream bytes, each where its characters go.
  // With a file that has offsets, each part goes to it as soon as it is
  // made, while it is still in the cache of the core that made it.
  OutputFile* const at = file != nullptr && !file->direct() ? file : nullptr;
  s.pieces.clear();
  for (std::size_t g = 0; g < s.segments.size(); ++g) {
    const VtuScratch::Segment& seg = s.segments[g];
    std::memcpy(s.text.data() + seg.text_at, s.tags.data() + seg.tags_at, seg.tags_size);
    if (at) at->write_at(seg.text_at, std::string_view(s.tags.data() + seg.tags_at, seg.tags_size));
    if (!seg.array) continue;  // the closing tags
    const std::size_t stream = kCountBytes + seg.bytes;
    for (std::size_t from = 0; from < stream; from += kPieceBytes) s.pieces.push_back({g, from, std::min(stream, from + kPieceBytes)});
  }
  run_tasks(pool, static_cast<int>(s.pieces.size()), [&](int t) {
    const VtuScratch::Piece& p = s.pieces[t];
    const VtuScratch::Segment& seg = s.segments[p.segment];
    const std::size_t to = seg.text_at + seg.tags_size + p.from / 3 * 4;
    encode_piece(seg, p.from, p.to, s.text.data() + to);
    if (at) at->write_at(to, std::string_view(s.text.data() + to, base64_size(p.to - p.from)));
  });
  if (file != nullptr && !at) file->write(std::string_view(s.text.data(), s.text_size));
}

void write_vtu(const std::string& path, const World& world, VtuScratch& scratch, WorkerPool* pool) {
  OutputFile file(path, "VTK file", OutputSync::kNoSync);
  make_vtu_text(world, scratch, pool, &file);
  file.commit();
}

VtkSeries::VtkSeries(const std::string& directory) : m_directory(directory) { make_directory(directory); }

std::string VtkSeries::collection_path() const { return (std::filesystem::path(m_directory) / "run.pvd").string(); }

std::string VtkSeries::frame_path(long long n) const {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06lld.vtu", n);
  return (std::filesystem::path(m_directory) / name).string();
}

void VtkSeries::write_collection() {
  std::string text = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"";
  text += kByteOrder;
  text += "\">\n  <Collection>\n";
  char line[160];
  for (std::size_t k = 0; k < m_times.size(); ++k) {
    std::snprintf(line, sizeof line, "    <DataSet timestep=\"%.17g\" group=\"\" part=\"0\" file=\"%s\"/>\n",
                  m_times[k], std::filesystem::path(frame_path(static_cast<long long>(k))).filename().c_str());
    text += line;
  }
  text += "  </Collection>\n</VTKFile>\n";
  write_output_file(collection_path(), text, "VTK file", OutputSync::kNoSync);
}

void VtkSeries::write(const World& world, WorkerPool* pool) {
  if (const std::string error = m_writer.wait(); !error.empty()) throw IoError(error);
  const long long number = m_frames;
  // The first frame's file; the writer opens each next one ahead of its frame.
  if (!m_file) m_file.emplace(frame_path(number), "VTK file", OutputSync::kNoSync);
  ++m_frames;
  m_last_step = world.step_count;
  if (pool != nullptr && pool->thread_count() > 1) {
    // Every thread of the run makes the frame and puts it in its file; the
    // writer only closes and renames it.
    make_vtu_text(world, m_scratch, pool, &*m_file);
    m_pending.world.time = world.time;  // (the job's captures fit std::function's own room: no allocation)
    m_writer.post([this, number] { finish_frame(number); });
    return;
  }
  // One copy, not two taking turns: the writer has nearly always finished the
  // last frame before the next is due, and a second copy would cost its
  // memory and, in the first frames, its page faults (as long as the copy itself).
  capture_vtk_snapshot(world, m_pending);
  m_writer.post([this, number] {
    make_vtu_text(m_pending.world, m_scratch, nullptr, &*m_file);
    finish_frame(number);
  });
}

void VtkSeries::finish_frame(long long number) {
  m_file->commit();
  m_file.reset();
  m_times.push_back(m_pending.world.time);
  write_collection();
  try {
    m_file.emplace(frame_path(number + 1), "VTK file", OutputSync::kNoSync);
  } catch (const InputError&) {
    m_file.reset();  // write() opens it and reports why, if a next frame comes
  }
}

void VtkSeries::finish() {
  const std::string error = m_writer.wait();
  m_file.reset();  // the next frame's file, opened ahead: none comes now
  if (!error.empty()) throw IoError(error);
}

}  // namespace sculpt
