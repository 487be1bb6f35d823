// VTK XML time series of a run (include/sculpt/vtk_series.h; the format is
// VTK's "XML File Formats": UnstructuredGrid, inline binary DataArrays).
#include <sculpt/vtk_series.h>

#include <sculpt/run_fields.h>
#include <sculpt/errors.h>
#include <sculpt/output_file.h>

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace sculpt {
namespace {

constexpr const char* kByteOrder = std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian";
constexpr std::uint8_t kVtkLine = 3;  // VTK_LINE

// Appends the base64 encoding (RFC 4648, with padding) of `n` bytes.
void append_base64(std::string& out, const unsigned char* in, std::size_t n) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const std::size_t start = out.size();
  out.resize(start + (n + 2) / 3 * 4);
  char* o = out.data() + start;
  std::size_t i = 0;
  for (; i + 3 <= n; i += 3, o += 4) {
    const std::uint32_t v = (std::uint32_t(in[i]) << 16) | (std::uint32_t(in[i + 1]) << 8) | in[i + 2];
    o[0] = kDigits[v >> 18];
    o[1] = kDigits[(v >> 12) & 63];
    o[2] = kDigits[(v >> 6) & 63];
    o[3] = kDigits[v & 63];
  }
  if (i < n) {
    const std::uint32_t v = (std::uint32_t(in[i]) << 16) | (i + 1 < n ? std::uint32_t(in[i + 1]) << 8 : 0u);
    o[0] = kDigits[v >> 18];
    o[1] = kDigits[(v >> 12) & 63];
    o[2] = i + 1 < n ? kDigits[(v >> 6) & 63] : '=';
    o[3] = '=';
  }
}

template <typename T>
constexpr const char* vtk_type() {
  if constexpr (std::is_same_v<T, double>) return "Float64";
  if constexpr (std::is_same_v<T, float>) return "Float32";
  if constexpr (std::is_same_v<T, std::int32_t>) return "Int32";
  if constexpr (std::is_same_v<T, std::uint8_t>) return "UInt8";
}

// Writes the DataArrays of one frame into one string; the buffers are reused.
class VtuBuilder {
 public:
  explicit VtuBuilder(std::string& out) : m_out(out) {}

  // A DataArray of `count` tuples of `components` values: the UInt64 byte
  // count, then the values, base64-encoded together (VTK's uncompressed
  // inline binary layout).
  template <typename T>
  void array(const char* name, const T* values, std::size_t count, int components = 1) {
    const std::uint64_t bytes = count * components * sizeof(T);
    m_bytes.resize(sizeof bytes + bytes);
    std::memcpy(m_bytes.data(), &bytes, sizeof bytes);
    if (bytes) std::memcpy(m_bytes.data() + sizeof bytes, values, bytes);
    char head[160];
    std::snprintf(head, sizeof head, "        <DataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\" format=\"binary\">\n          ",
                  vtk_type<T>(), name, components);
    m_out += head;
    append_base64(m_out, m_bytes.data(), m_bytes.size());
    m_out += "\n        </DataArray>\n";
  }
  void text(const char* s) { m_out += s; }

 private:
  std::string& m_out;
  std::vector<unsigned char> m_bytes;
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

}  // namespace

void capture_vtk_snapshot(const World& world, VtkSnapshot& out) {
  out.world.objects = world.objects;          // vector assignment: reuses the capacity
  out.world.connections = world.connections;
  out.world.time = world.time;
  out.world.step_count = world.step_count;
}

void write_vtu(const std::string& path, const VtkSnapshot& snapshot, std::string& out) {
  const World& w = snapshot.world;
  const ObjectStore& o = w.objects;
  const ConnectionStore& c = w.connections;
  const std::size_t n = o.size(), m = c.size();

  // Fields of the points.
  std::vector<std::int32_t> material(n), component;
  std::vector<double> strain, load;
  for (std::size_t i = 0; i < n; ++i) material[i] = static_cast<std::int32_t>(o.material[i]);
  label_components(w, component);
  object_strain_and_load(w, strain, load);
  std::vector<float> strain32(strain.begin(), strain.end()), load32(load.begin(), load.end());
  // Cells: one line per connection.
  std::vector<std::int32_t> connectivity(2 * m), offsets(m);
  std::vector<std::uint8_t> types(m, kVtkLine), kind(m);
  std::vector<float> tension(m), cell_strain(m);
  for (std::size_t k = 0; k < m; ++k) {
    connectivity[2 * k] = static_cast<std::int32_t>(c.a[k]);
    connectivity[2 * k + 1] = static_cast<std::int32_t>(c.b[k]);
    offsets[k] = static_cast<std::int32_t>(2 * k + 2);
    kind[k] = static_cast<std::uint8_t>(c.kind[k]);
    tension[k] = static_cast<float>(connection_tension(w, static_cast<Index>(k)));
    cell_strain[k] = static_cast<float>(connection_strain(w, static_cast<Index>(k)));
  }

  out.clear();
  out.reserve(64 * n + 24 * m + 4096);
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
  out += head;
  VtuBuilder b(out);
  b.text("      <PointData Scalars=\"material\" Vectors=\"velocity\">\n");
  b.array("velocity", o.velocity.empty() ? nullptr : o.velocity[0].data(), n, 3);
  b.array("radius", o.radius.data(), n);
  b.array("material", material.data(), n);
  b.array("fixed", o.fixed.data(), n);
  b.array("component", component.data(), n);
  b.array("strain", strain32.data(), n);
  b.array("load", load32.data(), n);
  b.text("      </PointData>\n      <CellData Scalars=\"tension\">\n");
  b.array("tension", tension.data(), m);
  b.array("strain", cell_strain.data(), m);
  b.array("kind", kind.data(), m);
  b.text("      </CellData>\n      <Points>\n");
  b.array("position", o.position.empty() ? nullptr : o.position[0].data(), n, 3);
  b.text("      </Points>\n      <Cells>\n");
  b.array("connectivity", connectivity.data(), 2 * m);
  b.array("offsets", offsets.data(), m);
  b.array("types", types.data(), m);
  b.text("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
  write_output_file(path, out, "VTK file");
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
  capture_vtk_snapshot(world, m_capture);
  if (const std::string error = m_writer.wait(); !error.empty()) throw IoError(error);
  std::swap(m_capture, m_pending);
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
