// Output files never clobber and never fail silently (include/sculpt/output_file.h):
// every writer (state files, CSV state, point clouds, meshes, PNG, key
// records, frames) writes a device node without replacing it, reports a full
// disk in plain words and leaves no partial file, keeps a replaced file's
// permissions, follows symbolic links and writes FIFOs directly.
//
// Devices are private nodes made in the test's own directory (mknod, as
// root), never /dev entries; the full disk is a 64 KiB tmpfs mounted here.
// Each is skipped with a message where the test may not make it.
#include <sculpt/errors.h>
#include <sculpt/mesh_export.h>
#include <sculpt/output_file.h>
#include <sculpt/png_file.h>
#include <sculpt/scene_loader.h>
#include <sculpt/sphere_file.h>
#include <sculpt/state_file.h>

#include <fcntl.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <thread>

#include "check.h"
#include "run_command.h"
#include "test_meshes.h"

using namespace sculpt;
namespace fs = std::filesystem;

namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool is_char_device(const std::string& path) {
  struct stat st{};
  return ::lstat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

// A private character device node (1,3 is null, 1,7 full, 1,5 zero) in the
// test's directory; false, with a message, where mknod is not permitted.
bool make_device(const std::string& path, unsigned minor) {
  ::unlink(path.c_str());
  if (::mknod(path.c_str(), S_IFCHR | 0666, makedev(1, minor)) == 0) return true;
  std::printf("skipped: cannot make the device node %s here (mknod: %s; it needs root)\n", path.c_str(),
              std::strerror(errno));
  return false;
}

// Names in `dir` that start with `prefix` and hold ".tmp." (a writer's temporary file).
int leftover_temporaries(const std::string& dir, const std::string& prefix) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with(prefix) && name.find(".tmp.") != std::string::npos) ++n;
  }
  return n;
}

// The error of `write`, or "" when it did not throw.
std::string error_of(const std::function<void()>& write) {
  try {
    write();
  } catch (const InputError& e) {
    return e.what();
  }
  return {};
}

Image noise_image(int w, int h) {
  Image im;
  im.resize(w, h);
  std::uint32_t x = 12345;
  for (auto& b : im.rgba) {
    x = x * 1664525u + 1013904223u;
    b = static_cast<std::uint8_t>(x >> 24);
  }
  return im;
}

World small_world() {
  World w = load_default_scene();
  return w;
}

// Every writer, writing to `path`.
struct Writer {
  const char* name;
  std::function<void(const std::string&)> write;
};

std::vector<Writer> all_writers() {
  static const World world = small_world();
  static const Image image = noise_image(64, 48);
  return {
      {"state file", [](const std::string& p) { save_state(p, world, {}, 1e-4); }},
      {"state CSV", [](const std::string& p) { write_state_csv(world, p); }},
      {"point cloud", [](const std::string& p) { export_point_cloud(world, p); }},
      {"PNG", [](const std::string& p) { write_png(p, image); }},
      {"key record", [](const std::string& p) { write_output_file(p, "0 left down\n1 end\n", "key record"); }},
  };
}

void devices_are_written_not_replaced() {
  if (!make_device("dev-null", 3)) return;
  for (const Writer& w : all_writers()) {
    const std::string error = error_of([&] { w.write("dev-null"); });
    CHECK(error.empty());
    if (!error.empty()) std::fprintf(stderr, "%s: %s\n", w.name, error.c_str());
    CHECK(is_char_device("dev-null"));
  }
  // A mesh export by extension: a device named like a mesh file.
  if (make_device("dev-null.obj", 3)) {
    CHECK(error_of([] { export_mesh(test_meshes::box(Vec3(0, 0, 0), Vec3(1, 1, 1)), "dev-null.obj"); }).empty());
    CHECK(is_char_device("dev-null.obj"));
  }
  CHECK(leftover_temporaries(".", "dev-null") == 0);
  // The command line, as the issue found it: --save, --export-points and --state-out to a device.
  const CommandResult r = run_sculpt("run --steps 5 --save dev-null --export-points dev-null --state-out dev-null");
  CHECK(r.status == 0);
  CHECK_CONTAINS(r.out, "state saved to dev-null");
  CHECK(is_char_device("dev-null"));
  ::unlink("dev-null");
  ::unlink("dev-null.obj");
}

void a_full_device_says_the_disk_is_full() {
  if (!make_device("dev-full", 7)) return;
  for (const Writer& w : all_writers()) {
    const std::string error = error_of([&] { w.write("dev-full"); });
    CHECK(message_has_all(error, {"cannot write", "'dev-full'", "the disk is full"}));
    CHECK(is_char_device("dev-full"));
  }
  const CommandResult r = run_sculpt("run --steps 5 --save dev-full");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cannot write state file 'dev-full': the disk is full");
  CHECK(is_char_device("dev-full"));
  ::unlink("dev-full");
}

// Mounts a `kib` KiB tmpfs at `dir`; false, with a message, where mounting is not permitted.
bool mount_small_disk(const std::string& dir, int kib) {
  fs::create_directories(dir);
  const std::string options = "size=" + std::to_string(kib) + "k";
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, options.c_str()) == 0) return true;
  std::printf("skipped: cannot mount a small tmpfs at %s (mount: %s; it needs root or CAP_SYS_ADMIN)\n", dir.c_str(),
              std::strerror(errno));
  return false;
}

// Fills the disk at `dir` (one file of zeros until it is full).
void fill_disk(const std::string& dir) {
  std::FILE* f = std::fopen((dir + "/filler").c_str(), "wb");
  if (f == nullptr) return;
  const std::string block(4096, '\0');
  while (std::fwrite(block.data(), 1, block.size(), f) == block.size()) {
  }
  std::fclose(f);
}

void a_full_disk_keeps_the_previous_file_and_no_partial_one() {
  const std::string disk = "small-disk";
  if (!mount_small_disk(disk, 64)) return;
  // A small frame fits; a larger one (noise does not compress: 256 KB) does not.
  const std::string frame = disk + "/frame.png";
  CHECK(error_of([&] { write_png(frame, noise_image(32, 32)); }).empty());
  const std::string before = read_all(frame);
  const std::string error = error_of([&] { write_png(frame, noise_image(256, 256), 0); });
  CHECK(message_has_all(error, {"cannot write PNG image 'small-disk/frame.png'", "the disk is full",
                                "the previous file is unchanged"}));
  CHECK(read_all(frame) == before);
  CHECK(leftover_temporaries(disk, "frame.png") == 0);
  // A new name: nothing is left behind.
  CHECK(message_has_all(error_of([&] { write_png(disk + "/new.png", noise_image(256, 256), 0); }),
                        {"the disk is full"}));
  CHECK(!fs::exists(disk + "/new.png"));
  CHECK(leftover_temporaries(disk, "new.png") == 0);

  // --record on a full disk: an error and exit 1, not "keys recorded" and an empty file.
  {
    std::ofstream("record.keys") << "0.001 1 down\n0.002 1 up\n0.003 left down\n0.01 end\n";
  }
  fill_disk(disk);
  CommandResult r = run_sculpt("run --script record.keys --record " + disk + "/keys.txt");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cannot write key record 'small-disk/keys.txt': the disk is full");
  CHECK(!contains(r.out, "keys recorded"));
  CHECK(!fs::exists(disk + "/keys.txt"));
  CHECK(leftover_temporaries(disk, "keys.txt") == 0);

  // Frames on a full disk: stops with "disk is full", and no partial frame is left.
  fs::remove(disk + "/filler");
  r = run_sculpt("run --steps 40 --every 10 --size 320x240 --frames " + disk + "/frames");
  if (contains(r.out, "OSMesa") && !contains(r.out, "disk is full")) {
    std::printf("skipped: frames on a full disk (no OSMesa context here)\n");
  } else {
    CHECK(r.status == 1);
    CHECK_CONTAINS(r.out, "the disk is full");
    CHECK(!contains(r.out, "Write Error"));
    if (fs::exists(disk + "/frames")) {
      for (const auto& e : fs::directory_iterator(disk + "/frames")) {
        CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
        CHECK(error_of([&] { read_png(e.path().string()); }).empty());  // whole frames only
      }
    }
  }

  // A VTK series on a full disk (its frames written in parts, at their
  // offsets, from the run's threads): exit 1 with "disk is full", and no
  // partial frame or temporary file is left.
  fs::remove_all(disk + "/frames");
  r = run_sculpt("run --steps 40 --threads 2 --vtk " + disk + "/vtk --vtk-every 10");
  CHECK(r.status == 1);
  CHECK_CONTAINS(r.out, "cannot write VTK file 'small-disk/vtk/frame_00000");
  CHECK_CONTAINS(r.out, "the disk is full");
  if (fs::exists(disk + "/vtk")) {
    for (const auto& e : fs::directory_iterator(disk + "/vtk")) {
      CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
      CHECK(e.path().extension() != ".vtu" || fs::file_size(e.path()) > 1000);  // whole frames only
    }
  }
  CHECK(::umount(disk.c_str()) == 0);
}

// Parts written at their offsets from two threads at once, out of order,
// make the file that one sequential write would.
void parts_written_at_their_offsets() {
  std::string whole(300000, ' ');
  for (std::size_t k = 0; k < whole.size(); ++k) whole[k] = static_cast<char>('a' + (k * 7919) % 26);
  {
    OutputFile f("parts.txt", "test file", OutputSync::kNoSync);
    const std::size_t part = 4096;
    const auto write_every_other = [&](std::size_t first) {  // from the end backwards
      for (std::size_t from = (whole.size() / part) * part; from + part > 0; from -= part) {
        if ((from / part) % 2 == first) f.write_at(from, std::string_view(whole).substr(from, part));
        if (from == 0) break;
      }
    };
    std::thread other(write_every_other, 1);
    write_every_other(0);
    other.join();
    CHECK(!f.failed());
    f.commit();
  }
  CHECK(read_all("parts.txt") == whole);
  CHECK(leftover_temporaries(".", "parts.txt") == 0);
}

void targets_of_other_kinds() {
  const World world = small_world();
  // A directory is refused.
  fs::create_directories("a-directory.state");
  CHECK(message_has_all(error_of([&] { save_state("a-directory.state", world, {}, 0.0); }),
                        {"cannot write state file 'a-directory.state'", "it is a directory"}));
  // A symbolic link is followed: the link stays, its target gets the data.
  {
    std::ofstream("link-target.csv") << "old\n";
  }
  ::unlink("link.csv");
  CHECK(::symlink("link-target.csv", "link.csv") == 0);
  CHECK(error_of([&] { write_state_csv(world, "link.csv"); }).empty());
  struct stat st{};
  CHECK(::lstat("link.csv", &st) == 0 && S_ISLNK(st.st_mode));
  CHECK(read_all("link-target.csv").starts_with("id,x,y,z,vx,vy,vz\n"));
  // A replaced file keeps its permissions.
  {
    std::ofstream("private.ply") << "old\n";
  }
  CHECK(::chmod("private.ply", 0640) == 0);
  CHECK(error_of([&] { export_point_cloud(world, "private.ply"); }).empty());
  CHECK(::stat("private.ply", &st) == 0 && (st.st_mode & 0777) == 0640);
  CHECK(read_all("private.ply").starts_with("ply\n"));
  // A FIFO is written directly (a reader on the other end gets the bytes), and stays a FIFO.
  ::unlink("pipe.state");
  CHECK(::mkfifo("pipe.state", 0600) == 0);
  std::string received;
  std::thread reader([&] { received = read_all("pipe.state"); });
  CHECK(error_of([&] { save_state("pipe.state", world, {}, 1e-4); }).empty());
  reader.join();
  CHECK(received.starts_with("SCULPTST"));
  CHECK(::lstat("pipe.state", &st) == 0 && S_ISFIFO(st.st_mode));
  ::unlink("pipe.state");
  // A missing directory, in plain words.
  CHECK(message_has_all(error_of([&] { write_state_csv(world, "no-such-dir/x.csv"); }),
                        {"'no-such-dir/x.csv'", "the directory does not exist"}));
}

void a_gltf_export_keeps_its_buffer_beside_it() {
  // The buffer is NAME.bin, named in the .gltf, with no temporary names left.
  const TriangleMesh mesh = test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 2);
  fs::remove_all("gltf-out");
  fs::create_directories("gltf-out");
  CHECK(error_of([&] { export_mesh(mesh, "gltf-out/bar.gltf"); }).empty());
  const std::string json = read_all("gltf-out/bar.gltf");
  CHECK_CONTAINS(json, "\"uri\": \"bar.bin\"");
  CHECK(fs::exists("gltf-out/bar.bin"));
  CHECK(fs::file_size("gltf-out/bar.bin") >= mesh.positions.size() * 12);
  int files = 0;
  for (const auto& e : fs::directory_iterator("gltf-out")) {
    (void)e;
    ++files;
  }
  CHECK(files == 2);
}

}  // namespace

int main() {
  RUN_TEST(devices_are_written_not_replaced);
  RUN_TEST(a_full_device_says_the_disk_is_full);
  RUN_TEST(a_full_disk_keeps_the_previous_file_and_no_partial_one);
  RUN_TEST(targets_of_other_kinds);
  RUN_TEST(parts_written_at_their_offsets);
  RUN_TEST(a_gltf_export_keeps_its_buffer_beside_it);
  return check_exit_code();
}
