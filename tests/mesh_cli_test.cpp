// `sculpt run` with meshes and state files, run as a user would run it:
// a mesh file to material, exports, save / load / continue, bad files.
// SCULPT_BINARY is the path of the built executable.
#include <sculpt/mesh_import.h>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include "check.h"
#include "test_meshes.h"

using namespace sculpt;

namespace {

struct Result {
  int status = -1;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& args) {
  const std::string cmd = std::string(SCULPT_BINARY) + " " + args + " 2>&1";
  Result r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  std::size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, pipe)) > 0) r.out.append(buf, got);
  const int raw = pclose(pipe);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  return r;
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void mesh_runs_and_exports() {
  test_meshes::write_obj(test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 3), "cli_bar.obj");
  const Result r = run("run cli_bar.obj --spacing 0.01 --mesh-fix x- --steps 300 --threads 1 --export cli_bar_out.stl "
                       "--export-points cli_points.ply --save cli_bar.state");
  CHECK(r.status == 0);
  // The mesh's 90 objects and three tools of 27 beside it (add_block_tools).
  CHECK(message_has_all(r.out, {"mesh: cli_bar.obj", "-> 90 objects at spacing 0.01 m", "tools: 3 blocks (81 objects)",
                                "objects: 171 (81 free, 90 fixed)",
                                "surface written to cli_bar_out.stl", "points written to cli_points.ply (171 objects)",
                                "state saved to cli_bar.state"}));
  const TriangleMesh out = import_mesh("cli_bar_out.stl");
  const TriangleMesh in = import_mesh("cli_bar.obj");
  CHECK(out.positions.size() == in.positions.size());
  CHECK(out.triangles.size() == in.triangles.size());
  const std::string ply = read_all("cli_points.ply");
  CHECK(message_has_all(ply, {"ply\n", "element vertex 171\n", "end_header\n"}));
  // The same with --mesh and a target count.
  const Result c = run("run --mesh cli_bar.obj --objects 500 --steps 2 --threads 1");
  CHECK(c.status == 0);
  CHECK(message_has_all(c.out, {"mesh: cli_bar.obj"}));
  // The saved mesh state continues and exports again.
  const Result l = run("run --load cli_bar.state --steps 10 --threads 1 --export cli_bar_again.obj");
  CHECK(l.status == 0);
  CHECK(message_has_all(l.out, {"saved state at t =", "surface written to cli_bar_again.obj"}));
}

void every_scene_exports_its_skin() {
  // The default scene has no imported mesh: --export writes the skin, which
  // reads back with the counts printed.
  const Result r = run("run --steps 10 --threads 1 --export cli_skin.obj");
  CHECK(r.status == 0);
  const std::size_t at = r.out.find("skin written to cli_skin.obj (");
  CHECK(at != std::string::npos);
  unsigned long vertices = 0, triangles = 0;
  if (at != std::string::npos) {
    std::sscanf(r.out.c_str() + at, "skin written to cli_skin.obj (%lu vertices, %lu triangles", &vertices, &triangles);
  }
  const TriangleMesh back = import_mesh("cli_skin.obj");
  CHECK(vertices > 1000 && back.positions.size() == vertices);
  CHECK(back.triangles.size() == triangles);
  // An imported mesh exports its own surface, or the skin when asked.
  test_meshes::write_obj(test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 3), "cli_skin_bar.obj");
  const Result s = run("run cli_skin_bar.obj --spacing 0.01 --steps 2 --threads 1 --surface skin --export cli_skin_bar.stl");
  CHECK(s.status == 0);
  CHECK(message_has_all(s.out, {"skin written to cli_skin_bar.stl", "1 pieces"}));
}

void render_takes_meshes_and_states() {
  test_meshes::write_obj(test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 3), "cli_render_bar.obj");
  Result r = run("render cli_render_bar.obj --spacing 0.01 --out cli_render_bar.png --size 160x90");
  CHECK(r.status == 0);
  CHECK(message_has_all(r.out, {"mesh: cli_render_bar.obj", "bound surface", "image: cli_render_bar.png"}));
  r = run("run --steps 5 --threads 1 --save cli_render.state");
  CHECK(r.status == 0);
  r = run("render --load cli_render.state --out cli_render_state.png --size 160x90 --draw both");
  CHECK(r.status == 0);
  CHECK(message_has_all(r.out, {"saved state", "skin", "image: cli_render_state.png"}));
  r = run("render --load cli_render.state --out x.png --export y.obj");  // render writes no export
  CHECK(r.status == 2);
}

void save_load_continue_matches() {
  const Result full = run("run --steps 400 --threads 1 --state-out cli_full.csv");
  const Result first = run("run --steps 200 --threads 1 --save cli_half.state");
  const Result second = run("run --load cli_half.state --steps 200 --threads 1 --state-out cli_resumed.csv");
  CHECK(full.status == 0);
  CHECK(first.status == 0);
  CHECK(second.status == 0);
  const std::string a = read_all("cli_full.csv"), b = read_all("cli_resumed.csv");
  CHECK(!a.empty());
  CHECK(a == b);
}

void bad_input_is_refused() {
  Result r = run("run --mesh no_such_mesh.obj --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"no_such_mesh.obj", "cannot open"}));
  test_meshes::write_text("cli_corrupt.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n");
  r = run("run cli_corrupt.ply --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"error: ", "cli_corrupt.ply"}));
  test_meshes::write_text("cli_empty.stl", "");
  r = run("run --mesh cli_empty.stl --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"cli_empty.stl", "empty"}));
  test_meshes::write_text("cli_flat.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  r = run("run --mesh cli_flat.obj --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"cli_flat.obj", "no volume"}));
  // Export problems are found before the run starts: no steps are taken.
  r = run("run --steps 100000 --export out.fbx");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"out.fbx", "unknown extension"}));
  CHECK(r.out.find("steps:") == std::string::npos);
  r = run("run --steps 100000 --export /proc/no/such/dir/out.obj");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"/proc/no/such/dir/out.obj", "no directory"}));
  CHECK(r.out.find("steps:") == std::string::npos);
  r = run("run --steps 100000 --save /proc/no/such/dir/x.state");
  CHECK(r.status == 1);
  CHECK(r.out.find("steps:") == std::string::npos);
  // --draw without anything drawn is refused.
  r = run("run --steps 1 --draw spheres");
  CHECK(r.status == 2);
  CHECK(message_has_all(r.out, {"--draw"}));
  // A truncated save.
  const std::string good = read_all("cli_half.state");
  std::ofstream("cli_truncated.state", std::ios::binary).write(good.data(), static_cast<std::streamsize>(good.size() / 3));
  r = run("run --load cli_truncated.state --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"cli_truncated.state", "truncated"}));
}

void scene_imports() {
  test_meshes::write_obj(test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 3), "import_bar.obj");
  test_meshes::write_text("import_scene.toml", R"([world]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "clay"
stiffness = 5000.0
bond_damping = 0.3
tolerance = 4.0

[[block]]
material = "clay"
counts = [3, 3, 3]
spacing = 0.01
radius = 0.0055
center = [0.0, 0.0, -0.2]
fixed = true

[[import]]
file = "import_bar.obj"
material = "clay"
spacing = 0.01
center = [0.0, 0.0, 0.1]
fixed_faces = ["-x"]
)");
  Result r = run("run import_scene.toml --steps 20 --threads 1 --export import_out.obj");
  CHECK(r.status == 0);
  CHECK(message_has_all(r.out, {"objects: 117 (81 free, 36 fixed)", "surface written to import_out.obj"}));
  test_meshes::write_text("import_missing.toml", "[[material]]\nname = \"clay\"\n\n[[import]]\nfile = \"nowhere.stl\"\n");
  r = run("run import_missing.toml --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"import_missing.toml:5:", "import[0].file", "nowhere.stl", "cannot open"}));
  test_meshes::write_text("import_typo.toml", "[[material]]\nname = \"clay\"\n\n[[import]]\nfile = \"import_bar.obj\"\nspaceing = 0.01\n");
  r = run("run import_typo.toml --steps 1");
  CHECK(r.status == 1);
  CHECK(message_has_all(r.out, {"import_typo.toml:6:", "spaceing", "did you mean \"spacing\""}));
}

void bare_sculpt_opens_a_mesh() {
  // `sculpt MESH` opens the session on the mesh's material (headless here).
  test_meshes::write_obj(test_meshes::box(Vec3(0, 0, 0), Vec3(0.1, 0.03, 0.03), 3), "bare_bar.obj");
  test_meshes::write_text("bare_keys.txt", "");
  const Result r = run("bare_bar.obj --headless --script bare_keys.txt");
  CHECK(r.status == 0);
  // The default fill asks for 4000 objects and gets them within 3%.
  const std::size_t at = r.out.find("-> ");
  const long objects = at == std::string::npos ? 0 : std::atol(r.out.c_str() + at + 3);
  CHECK(objects >= 3880 && objects <= 4120);
  const std::string counted = std::to_string(objects) + " objects";
  CHECK(message_has_all(r.out, {"mesh: bare_bar.obj", "session: headless", counted.c_str()}));
  const Result missing = run("no_such_file.stl --headless");
  CHECK(missing.status == 2);
  CHECK(message_has_all(missing.out, {"no_such_file.stl"}));
}

}  // namespace

int main() {
  RUN_TEST(mesh_runs_and_exports);
  RUN_TEST(every_scene_exports_its_skin);
  RUN_TEST(render_takes_meshes_and_states);
  RUN_TEST(save_load_continue_matches);
  RUN_TEST(bad_input_is_refused);
  RUN_TEST(scene_imports);
  RUN_TEST(bare_sculpt_opens_a_mesh);
  return check_exit_code();
}
