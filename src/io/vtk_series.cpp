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

// The text of a frame on its way into its file, in pieces of about kPiece
// bytes: what was just encoded is still in the cache when the kernel copies
// it, and there is no buffer of the whole file.
class FrameText {
 public:
  static constexpr std::size_t kPiece = 256 * 1024;
  static constexpr std::size_t kMaxReserve = 64 * 1024;  // the most room() gives at once

  FrameText(OutputFile& file, std::vector<char>& buffer) : m_file(file), m_buffer(buffer) {
    m_buffer.resize(kPiece + kMaxReserve);  // once: the scratch keeps it
  }
  /// Room for `n` <= kMaxReserve characters at the end; advance() by what was written.
  char* room(std::size_t n) {
    if (m_used + n > m_buffer.size()) flush();
    return m_buffer.data() + m_used;
  }
  void advance(std::size_t n) {
    m_used += n;
    if (m_used >= kPiece) flush();
  }
  void append(const char* s, std::size_t n) {
    if (n > kMaxReserve) {
      flush();
      m_file.write(std::string_view(s, n));
      return;
    }
    std::memcpy(room(n), s, n);
    advance(n);
  }
  void append(const char* s) { append(s, std::strlen(s)); }
  void flush() {
    m_file.write(std::string_view(m_buffer.data(), m_used));
    m_used = 0;
  }

 private:
  OutputFile& m_file;
  std::vector<char>& m_buffer;
  std::size_t m_used = 0;
};

// Base64 (RFC 4648, with padding) of the bytes as they arrive, so that a
// DataArray's byte count and its values are encoded as one stream without
// first copying them together. Two output characters per 12 input bits come
// from one table look-up.
class Base64Stream {
 public:
  explicit Base64Stream(FrameText& out) : m_out(out) {}
  void add(const void* data, std::size_t n) {
    const auto* in = static_cast<const unsigned char*>(data);
    while (m_held > 0 && m_held < 3 && n > 0) {  // complete the group left from the last call
      m_hold[m_held++] = *in++;
      --n;
    }
    if (m_held == 3) {
      encode(m_hold, 3);
      m_held = 0;
    }
    const std::size_t whole = n / 3 * 3;
    encode(in, whole);
    for (std::size_t k = whole; k < n; ++k) m_hold[m_held++] = in[k];
  }
  /// Encodes what is held, with padding; the stream is then empty.
  void finish() {
    if (m_held == 0) return;
    static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const std::uint32_t v = (std::uint32_t(m_hold[0]) << 16) | (m_held > 1 ? std::uint32_t(m_hold[1]) << 8 : 0u);
    const char tail[4] = {kDigits[v >> 18], kDigits[(v >> 12) & 63], m_held > 1 ? kDigits[(v >> 6) & 63] : '=', '='};
    m_out.append(tail, 4);
    m_held = 0;
  }

 private:
  void encode(const unsigned char* in, std::size_t n) {  // n a multiple of 3
    constexpr std::size_t kSlice = FrameText::kMaxReserve / 4 * 3;  // a multiple of 6
    while (n > 0) {
      const std::size_t take = std::min(n, kSlice);
      char* o = m_out.room(take / 3 * 4);
      std::size_t i = 0;
      // Six bytes (four 12-bit values) at a time, read as one 8-byte word.
      for (; i + 8 <= take; i += 6, o += 8) {
        std::uint64_t w;
        std::memcpy(&w, in + i, 8);
        if constexpr (std::endian::native == std::endian::little) w = __builtin_bswap64(w);
        std::memcpy(o, kBase64Pairs.c[(w >> 52) & 4095], 2);
        std::memcpy(o + 2, kBase64Pairs.c[(w >> 40) & 4095], 2);
        std::memcpy(o + 4, kBase64Pairs.c[(w >> 28) & 4095], 2);
        std::memcpy(o + 6, kBase64Pairs.c[(w >> 16) & 4095], 2);
      }
      for (; i < take; i += 3, o += 4) {
        const std::uint32_t v = (std::uint32_t(in[i]) << 16) | (std::uint32_t(in[i + 1]) << 8) | in[i + 2];
        std::memcpy(o, kBase64Pairs.c[v >> 12], 2);
        std::memcpy(o + 2, kBase64Pairs.c[v & 4095], 2);
      }
      m_out.advance(take / 3 * 4);
      in += take;
      n -= take;
    }
  }

  FrameText& m_out;
  unsigned char m_hold[3] = {};
  int m_held = 0;
};

template <typename T>
constexpr const char* vtk_type() {
  if constexpr (std::is_same_v<T, double>) return "Float64";
  if constexpr (std::is_same_v<T, float>) return "Float32";
  if constexpr (std::is_same_v<T, std::int32_t>) return "Int32";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "UInt8";
}

// Writes the DataArrays of one frame: VTK's uncompressed inline binary
// layout, the UInt64 byte count and then the values, base64-encoded together.
class VtuBuilder {
 public:
  explicit VtuBuilder(FrameText& out) : m_out(out) {}

  // A DataArray of `count` tuples of `components` values, from memory.
  template <typename T>
  void array(const char* name, const T* values, std::size_t count, int components = 1) {
    Base64Stream b64 = begin<T>(name, count, components);
    if (count) b64.add(values, count * components * sizeof(T));
    end(b64);
  }
  // A DataArray of `count` values (count / components tuples), value(k) for
  // k = 0 .. count - 1, encoded as they are made (in blocks on the stack, no
  // array of them).
  template <typename T, typename F>
  void generated(const char* name, std::size_t count, int components, F value) {
    Base64Stream b64 = begin<T>(name, count / components, components);
    T block[3 * 1024];
    for (std::size_t k = 0; k < count;) {
      const std::size_t n = std::min<std::size_t>(std::size(block), count - k);
      for (std::size_t q = 0; q < n; ++q) block[q] = value(k + q);
      b64.add(block, n * sizeof(T));
      k += n;
    }
    end(b64);
  }
  void text(const char* s) { m_out.append(s); }

 private:
  template <typename T>
  Base64Stream begin(const char* name, std::size_t count, int components) {
    char head[160];
    std::snprintf(head, sizeof head, "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"binary\">\n          ",
                  vtk_type<T>(), name, components);
    m_out.append(head);
    Base64Stream b64(m_out);
    const std::uint64_t bytes = count * components * sizeof(T);
    b64.add(&bytes, sizeof bytes);
    return b64;
  }
  void end(Base64Stream& b64) {
    b64.finish();
    m_out.append("\n        </DataArray>\n");
  }

  FrameText& m_out;
};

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

void write_vtu(const std::string& path, const VtkSnapshot& snapshot, VtuScratch& scratch) {
  const World& w = snapshot.world;
  const ObjectStore& o = w.objects;
  const ConnectionStore& c = w.connections;
  const std::size_t n = o.size(), m = c.size();

  // One pass over the connections: each one's tension and strain, and the
  // fields of its two objects.
  reserve_mapped(scratch.component, n);
  label_components(w, scratch.component);
  reserve_mapped(scratch.strain, n);
  reserve_mapped(scratch.load, n);
  scratch.strain.assign(n, 0.0);
  scratch.load.assign(n, 0.0);
  reserve_mapped(scratch.tension, m);
  reserve_mapped(scratch.cell_strain, m);
  scratch.tension.resize(m);
  scratch.cell_strain.resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    const Index i = c.a[k], j = c.b[k];
    const ConnectionMeasure f =
        measure_connection((o.position[j] - o.position[i]).norm(), c.rest_length[k], c.stiffness[k], c.tolerance[k]);
    scratch.tension[k] = static_cast<float>(f.tension);
    scratch.cell_strain[k] = static_cast<float>(f.strain);
    fold_object_fields(f, scratch.strain[i], scratch.load[i]);
    fold_object_fields(f, scratch.strain[j], scratch.load[j]);
  }

  OutputFile file(path, "VTK file");
  FrameText out(file, scratch.piece);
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
  out.append(head);
  VtuBuilder b(out);
  b.text("      <PointData Scalars=\"material\" Vectors=\"velocity\">\n");
  b.array("velocity", o.velocity.empty() ? nullptr : o.velocity[0].data(), n, 3);
  b.array("radius", o.radius.data(), n);
  b.generated<std::int32_t>("material", n, 1, [&](std::size_t i) { return static_cast<std::int32_t>(o.material[i]); });
  b.array("fixed", o.fixed.data(), n);
  b.array("component", scratch.component.data(), n);
  b.generated<float>("strain", n, 1, [&](std::size_t i) { return static_cast<float>(scratch.strain[i]); });
  b.generated<float>("load", n, 1, [&](std::size_t i) { return static_cast<float>(scratch.load[i]); });
  b.text("      </PointData>\n      <CellData Scalars=\"tension\">\n");
  b.array("tension", scratch.tension.data(), m);
  b.array("strain", scratch.cell_strain.data(), m);
  static_assert(sizeof(ConnectionKind) == 1);
  b.array("kind", reinterpret_cast<const std::uint8_t*>(c.kind.data()), m);
  b.text("      </CellData>\n      <Points>\n");
  b.array("position", o.position.empty() ? nullptr : o.position[0].data(), n, 3);
  b.text("      </Points>\n      <Cells>\n");
  b.generated<std::int32_t>("connectivity", 2 * m, 1, [&](std::size_t q) {
    return static_cast<std::int32_t>(q & 1 ? c.b[q >> 1] : c.a[q >> 1]);
  });
  b.generated<std::int32_t>("offsets", m, 1, [](std::size_t k) { return static_cast<std::int32_t>(2 * k + 2); });
  b.generated<std::uint8_t>("types", m, 1, [](std::size_t) { return kVtkLine; });
  b.text("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
  out.flush();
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
  write_output_file(collection_path(), text, "VTK file");
}

void VtkSeries::write(const World& world) {
  // One copy, not two taking turns: the writer has nearly always finished the
  // last frame before the next is due, and a second copy would cost its
  // memory and, in the first frames, its page faults (as long as the copy itself).
  if (const std::string error = m_writer.wait(); !error.empty()) throw IoError(error);
  capture_vtk_snapshot(world, m_pending);
  const long long number = m_frames++;
  m_last_step = world.step_count;
  m_writer.post([this, number] {
    write_vtu(frame_path(number), m_pending, m_scratch);
    m_times.push_back(m_pending.world.time);
    write_collection();
  });
}

void VtkSeries::finish() {
  if (const std::string error = m_writer.wait(); !error.empty()) throw IoError(error);
}

}  // namespace sculpt
