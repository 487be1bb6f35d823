// Mesh import through assimp, in a child process with bounded memory.
//
// assimp trusts the counts in a file's header: an OFF file claiming 10^9
// faces made it allocate 16 GB before failing. The importer therefore runs in
// a fork()ed child under RLIMIT_AS (the parent's current address space plus
// MeshImportLimits::max_memory_bytes) and RLIMIT_CPU; the child sends the
// triangles back through a pipe, or assimp's message, and exits. A child that
// dies (out of memory, out of time, a crash inside assimp) becomes an
// InputError naming the file; the parent's session is untouched.
#include "text_file.h"
#include <sculpt/mesh_import.h>

#include <sculpt/manipulator.h>

#include <sculpt/lattice.h>
#include <sculpt/errors.h>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <algorithm>
#include <cmath>
#include <limits>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <limits>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <new>
#include <sstream>

namespace sculpt {
namespace {

constexpr unsigned kImportFlags =
    aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_ValidateDataStructure;

// ---- child side ---------------------------------------------------------

bool write_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

void collect(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, TriangleMesh& out) {
  const aiMatrix4x4 m = parent * node->mTransformation;
  for (unsigned k = 0; k < node->mNumMeshes; ++k) {
    const aiMesh* mesh = scene->mMeshes[node->mMeshes[k]];
    const Index base = static_cast<Index>(out.positions.size());
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = m * mesh->mVertices[v];
      out.positions.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      out.triangles.push_back({base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collect(scene, node->mChildren[c], m, out);
}

[[noreturn]] void child_import(const std::string& path, const MeshImportLimits& limits, int cpu_seconds, int fd) {
  const auto send_error = [&](const std::string& message) {
    const char tag = 'E';
    write_all(fd, &tag, 1);
    write_all(fd, message.data(), message.size());
    ::close(fd);
    ::_exit(0);
  };
  // The address space already in use (shared libraries, the parent's heap and
  // thread stacks) plus the allowance.
  long pages = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
    std::fclose(f);
  }
  const rlim_t used = static_cast<rlim_t>(pages) * static_cast<rlim_t>(::sysconf(_SC_PAGESIZE));
  rlimit as{used + limits.max_memory_bytes, used + limits.max_memory_bytes};
  ::setrlimit(RLIMIT_AS, &as);
  rlimit cpu{static_cast<rlim_t>(cpu_seconds), static_cast<rlim_t>(cpu_seconds) + 1};
  ::setrlimit(RLIMIT_CPU, &cpu);
  try {
    TriangleMesh mesh;
    {
      Assimp::Importer importer;
      const aiScene* scene = importer.ReadFile(path, kImportFlags);
      if (scene == nullptr || scene->mRootNode == nullptr) {
        const char* reason = importer.GetErrorString();
        send_error(reason != nullptr && *reason ? reason : "assimp could not read it");
      }
      collect(scene, scene->mRootNode, aiMatrix4x4(), mesh);
    }
    const char tag = 'O';
    const std::uint64_t nv = mesh.positions.size(), nt = mesh.triangles.size();
    bool ok = write_all(fd, &tag, 1) && write_all(fd, &nv, sizeof nv) && write_all(fd, &nt, sizeof nt);
    ok = ok && write_all(fd, mesh.positions.data(), nv * sizeof(Vec3));
    ok = ok && write_all(fd, mesh.triangles.data(), nt * sizeof(std::array<Index, 3>));
    ::close(fd);
    ::_exit(ok ? 0 : 3);
  } catch (const std::bad_alloc&) {
    send_error("out of memory while importing (more than " +
               std::to_string(limits.max_memory_bytes >> 20) +
               " MiB): the file claims more data than it can hold, or is too large");
  } catch (const std::exception& e) {
    send_error(e.what());
  } catch (...) {
    send_error("assimp failed with an unknown error");
  }
  ::_exit(4);
}

// ---- parent side --------------------------------------------------------

// A cheap look at the header of formats whose counts assimp trusts: a file
// that claims far more data than it holds is refused before the importer
// allocates for the claim. Returns what is wrong, or "" when nothing is seen.
std::string claimed_size_problem(const std::string& path, const std::string& ext, std::uint64_t size) {
  std::ifstream in(path, std::ios::binary);
  std::string head(4096, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    if (at + 4 <= head.size()) std::memcpy(&v, head.data() + at, 4);
    return static_cast<std::uint64_t>(v);
  };
  const auto claims = [&](std::uint64_t claimed, const std::string& what) {
    return "the header claims " + what + " (" + std::to_string(claimed) + " bytes) but the file has " +
           std::to_string(size) + " bytes";
  };
  if (ext == "glb") {
    if (head.size() < 12 || head.compare(0, 4, "glTF") != 0) return "not a binary glTF file (no 'glTF' header)";
    if (u32(8) > size) return claims(u32(8), "a total length");
    if (u32(4) == 1) {  // glTF 1.0 binary: the content's length follows
      if (20 + u32(12) > size) return claims(20 + u32(12), "its content");
    } else if (head.size() >= 20 && 20 + u32(12) > size) {
      return claims(20 + u32(12), "its first chunk");
    }
    return {};
  }
  if (ext == "stl") {
    const bool ascii = head.compare(0, 5, "solid") == 0 && head.find("facet") != std::string::npos;
    if (!ascii && size >= 84 && 84 + 50 * u32(80) > size) return claims(84 + 50 * u32(80), std::to_string(u32(80)) + " triangles");
    return {};
  }
  if (ext == "off") {
    std::istringstream text(head);
    std::string magic;
    text >> magic;
    if (magic.find("OFF") == std::string::npos || magic.find("BINARY") != std::string::npos) return {};
    std::string word;
    std::uint64_t counts[2] = {0, 0};
    for (int k = 0; k < 2 && text >> word;) {
      if (word[0] == '#') {
        std::getline(text, word);
        continue;
      }
      try {
        counts[k++] = std::stoull(word);
      } catch (const std::exception&) {
        return {};
      }
    }
    // A vertex needs at least "0 0 0\n", a face "3 0 1 2\n".
    const std::uint64_t least = 6 * counts[0] + 8 * counts[1];
    if (least > size + 64) return claims(least, std::to_string(counts[0]) + " vertices and " + std::to_string(counts[1]) + " faces");
    return {};
  }
  if (ext == "ply") {
    const std::size_t end = head.find("end_header");
    if (head.compare(0, 3, "ply") != 0 || end == std::string::npos) return {};
    std::istringstream text(head.substr(0, end));
    std::string line;
    bool binary = false;
    std::uint64_t least = 0, count = 0, element = 0;
    const auto flush = [&] { least += count * element; };
    while (std::getline(text, line)) {
      std::istringstream words(line);
      std::string key, type;
      words >> key;
      if (key == "format") {
        words >> type;
        binary = type != "ascii";
      } else if (key == "element") {
        flush();
        std::string name;
        words >> name >> count;
        element = 0;
      } else if (key == "property") {
        words >> type;
        if (!binary) {
          element += 2;  // "0 "
        } else if (type == "list") {
          std::string count_type;
          words >> count_type;
          element += count_type.find('8') != std::string::npos || count_type.find("char") != std::string::npos ? 1 : 2;
        } else {
          element += type.find('8') != std::string::npos || type.find("char") != std::string::npos ? 1 : 2;
        }
      }
    }
    flush();
    if (least > size) return claims(least, "its elements");
  }
  return {};
}

}  // namespace

bool is_mesh_file(const std::string& path) {
  const std::string ext = extension_of(path);
  if (ext.empty() || ext == "toml") return false;
  Assimp::Importer importer;
  return importer.IsExtensionSupported("." + ext);
}

int import_cpu_seconds(const MeshImportLimits& limits, std::uint64_t bytes) {
  const double mib = static_cast<double>(bytes) / double(1 << 20);
  const double seconds = std::ceil(limits.min_cpu_seconds + limits.cpu_seconds_per_mib * mib);
  return static_cast<int>(std::clamp(seconds, 1.0, static_cast<double>(std::max(limits.max_cpu_seconds, 1))));
}

TriangleMesh import_mesh(const std::string& path, const MeshImportLimits& limits) {
  const std::string where = "mesh file '" + path + "'";
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) {
    throw InputError("cannot open " + where + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw InputError("cannot open " + where + ": not a regular file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError("cannot open " + where + ": " + std::strerror(errno));
  }
  if (st.st_size == 0) throw InputError(where + ": the file is empty");
  if (static_cast<std::size_t>(st.st_size) > limits.max_file_bytes) {
    throw InputError(where + ": " + std::to_string(st.st_size >> 20) + " MiB is larger than the " +
                     std::to_string(limits.max_file_bytes >> 20) + " MiB limit");
  }
  const std::string problem = claimed_size_problem(path, extension_of(path), static_cast<std::uint64_t>(st.st_size));
  if (!problem.empty()) throw InputError("cannot import " + where + ": " + problem);

  const int cpu_seconds = import_cpu_seconds(limits, static_cast<std::uint64_t>(st.st_size));
  int fds[2];
  if (::pipe(fds) != 0) throw InputError("cannot import " + where + ": pipe: " + std::strerror(errno));
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw InputError("cannot import " + where + ": fork: " + std::strerror(errno));
  }
  if (pid == 0) {
    ::close(fds[0]);
    child_import(path, limits, cpu_seconds, fds[1]);
  }
  ::close(fds[1]);
  std::string data;
  char buf[1 << 16];
  for (;;) {
    const ssize_t r = ::read(fds[0], buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    data.append(buf, static_cast<std::size_t>(r));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    std::string why = sig == SIGXCPU || sig == SIGKILL
                          ? "the importer ran out of time (" + std::to_string(cpu_seconds) +
                                " s CPU for a file of this size: assimp may be looping on a malformed file)"
                          : std::string("the importer crashed (") + strsignal(sig) + ")";
    throw InputError("cannot import " + where + ": " + why);
  }
  if (data.empty()) throw InputError("cannot import " + where + ": the importer stopped without an answer");
  if (data[0] == 'E') {
    std::string reason = data.substr(1);
    if (reason.find("bad_alloc") != std::string::npos) {
      reason = "out of memory while importing (over the " + std::to_string(limits.max_memory_bytes >> 20) +
               " MiB bound): the file claims more data than it holds, or is too large";
    }
    throw InputError("cannot import " + where + ": " + reason);
  }
  TriangleMesh mesh;
  std::uint64_t nv = 0, nt = 0;
  const std::size_t head = 1 + 2 * sizeof(std::uint64_t);
  if (data.size() < head || data[0] != 'O') throw InputError("cannot import " + where + ": a garbled answer");
  std::memcpy(&nv, data.data() + 1, sizeof nv);
  std::memcpy(&nt, data.data() + 1 + sizeof nv, sizeof nt);
  if (data.size() != head + nv * sizeof(Vec3) + nt * sizeof(std::array<Index, 3>)) {
    throw InputError("cannot import " + where + ": a truncated answer from the importer");
  }
  mesh.positions.resize(nv);
  mesh.triangles.resize(nt);
  // (An empty vector's data() may be null, which memcpy must not be given.)
  if (nv > 0) std::memcpy(static_cast<void*>(mesh.positions.data()), data.data() + head, nv * sizeof(Vec3));
  if (nt > 0) {
    std::memcpy(mesh.triangles.data(), data.data() + head + nv * sizeof(Vec3), nt * sizeof(std::array<Index, 3>));
  }
  for (const Vec3& p : mesh.positions) {
    if (!p.allFinite()) throw InputError(where + ": a vertex is not a finite number");
  }
  if (mesh.triangles.empty()) {
    throw InputError(where + ": no triangles (a point cloud, lines, or an empty scene)");
  }
  // Weld at a tiny fraction of the size, so STL's per-triangle vertices and
  // vertices split by normals or UVs become one.
  const Box b = mesh_bounds(mesh);
  const double diag = (b.max - b.min).norm();
  TriangleMesh welded = weld_by_position(mesh, diag * 1e-9);
  // Inward-wound or mixed-winding files (DirectX .x, some FBX and Blender
  // exports) become counter-clockwise outside, as the fill and drawing expect.
  orient_outward(welded);
  return welded;
}

Surface add_mesh_material(World& world, const std::string& path, const MeshMaterialOptions& options) {
  TriangleMesh mesh = import_mesh(path);
  place_mesh(mesh, options.placement);
  MeshFill fill;
  try {
    fill = fill_mesh(world, mesh, options.fill);
  } catch (const MeshError& e) {
    throw InputError("mesh file '" + path + "': " + e.what());
  }
  // Sides to fix: "x-", "z+", ... separated by commas.
  std::size_t from = 0;
  while (from < options.fix_side.size()) {
    std::size_t to = options.fix_side.find(',', from);
    if (to == std::string::npos) to = options.fix_side.size();
    const std::string side = options.fix_side.substr(from, to - from);
    from = to + 1;
    if (side.size() != 2 || side[0] < 'x' || side[0] > 'z' || (side[1] != '-' && side[1] != '+')) {
      throw InputError("fix side '" + side + "': expected x-, x+, y-, y+, z- or z+");
    }
    const int axis = side[0] - 'x';
    const bool max_side = side[1] == '+';
    double extreme = max_side ? -INFINITY : INFINITY;
    for (Index i = fill.first; i < fill.first + fill.count; ++i) {
      const double c = world.objects.position[i][axis];
      extreme = max_side ? std::max(extreme, c) : std::min(extreme, c);
    }
    for (Index i = fill.first; i < fill.first + fill.count; ++i) {
      if (std::fabs(world.objects.position[i][axis] - extreme) < 0.5 * fill.spacing) {
        world.objects.set_fixed(i, true);
      }
    }
  }
  Surface surface = bind_surface(world, mesh, fill);
  surface.color = world.materials[options.fill.material].color;
  return surface;
}

Index add_block_tools(World& world) {
  const ObjectStore& obj = world.objects;
  if (obj.size() == 0) return 0;
  Box b{Vec3::Constant(std::numeric_limits<double>::infinity()), Vec3::Constant(-std::numeric_limits<double>::infinity())};
  double radius = 0.0;
  for (Index i = 0; i < obj.size(); ++i) {
    b.min = b.min.cwiseMin(obj.position[i] - Vec3::Constant(obj.radius[i]));
    b.max = b.max.cwiseMax(obj.position[i] + Vec3::Constant(obj.radius[i]));
    radius = std::max(radius, obj.radius[i]);
  }
  const double edge = std::max((b.max - b.min).maxCoeff() / 5.0, 3.0 * radius / 0.55);
  // Material out of any sensible range (the checks before the run refuse
  // it, naming its objects): no tools beside it.
  if (!(std::isfinite(4.0 * edge) && b.min.allFinite() && b.max.allFinite() &&
        (b.max + Vec3::Constant(4.0 * edge)).allFinite())) {
    return 0;
  }
  Material steel = material_preset("steel");
  steel.name = "steel";
  Index material = world.find_material(steel.name);
  if (material == kNoIndex) {
    world.materials.push_back(steel);
    material = static_cast<Index>(world.materials.size() - 1);
  }
  BlockDesc d;
  d.counts = {3, 3, 3};
  d.spacing = edge / 3.0;
  d.radius = 0.55 * d.spacing;
  d.material = material;
  d.fixed = true;
  const double half = d.spacing + d.radius;  // from a block's centre to its side
  const double away = 0.5 * edge + half;     // from the material's bounds to a tool's centre
  const Vec3 c = 0.5 * (b.min + b.max);
  double side_z = c.z();
  if (world.settings.floor.enabled) side_z = std::max(side_z, world.settings.floor.height + half + 0.05 * edge);
  const Vec3 centers[3] = {Vec3(c.x(), c.y(), b.max.z() + away), Vec3(c.x(), b.max.y() + away, side_z),
                           Vec3(b.max.x() + away, c.y(), side_z)};
  Index added = 0;
  for (int t = 0; t < 3; ++t) {
    d.center = centers[t];
    d.group = world.group_index(std::string(kManipulatorPrefix) + "-" + std::to_string(t + 1));
    added += add_block(world, d).count;
  }
  return added;
}

World world_from_mesh(const std::string& path, const MeshMaterialOptions& options, Surface& surface) {
  World world;
  world.settings.gravity = Vec3(0.0, 0.0, -9.81);
  world.settings.dt_safety = 0.8;
  Material clay = default_clay();
  clay.name = "mesh";
  world.materials.push_back(clay);
  MeshMaterialOptions o = options;
  o.fill.material = 0;
  surface = add_mesh_material(world, path, o);
  surface.color = clay.color;
  // The implicit integrator at a frame's step, on a floor under the mesh.
  world.settings.integrator = Integrator::kImplicitEuler;
  double lowest = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < world.objects.size(); ++i) {
    lowest = std::min(lowest, world.objects.position[i].z() - world.objects.radius[i]);
  }
  if (std::isfinite(lowest)) {
    // A free mesh stands on the floor; one held by fixed objects hangs above
    // it with room to bend by its own height.
    double highest = lowest;
    bool held = false;
    for (Index i = 0; i < world.objects.size(); ++i) {
      highest = std::max(highest, world.objects.position[i].z() + world.objects.radius[i]);
      held = held || world.objects.fixed[i] != 0;
    }
    world.settings.floor.enabled = true;
    world.settings.floor.height = held ? lowest - (highest - lowest) : lowest;
  }
  return world;
}

}  // namespace sculpt
