// Sphere lists and state CSV: parsing, error messages with line numbers, round trip.
#include <sculpt/errors.h>
#include <sculpt/sphere_file.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "check.h"

using namespace sculpt;

namespace {

const char* const kPath = "sphere_file_test.txt";

void write(const std::string& text, const char* path = kPath) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string slurp(const char* path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Reads `text` from a file expecting an InputError containing every one of `parts`.
void expect_error(const std::string& text, std::initializer_list<const char*> parts) {
  write(text);
  try {
    (void)read_sphere_file(kPath);
    std::fprintf(stderr, "expected an InputError for:\n%s\n", text.c_str());
    CHECK(false);
  } catch (const InputError& e) {
    const std::string message = e.what();
    if (std::getenv("SCENE_TEST_VERBOSE") != nullptr) std::printf("  %s\n", message.c_str());
    CHECK(message_has_all(message, parts));
  }
}

void test_parse() {
  write("# a header comment\n"
        "\n"
        "0 0 0 1\n"
        "  1.5\t-2.25   3e-3 0.5   # trailing comment\n"
        "\r\n"
        "-1e2 +4 .5 0\r\n"
        "   # indented comment\n"
        "7 8 9 10");  // no final newline
  const SphereSet s = read_sphere_file(kPath);
  CHECK(s.centers.size() == 4u);
  CHECK(s.radii.size() == 4u);
  CHECK(s.centers[0] == Vec3(0, 0, 0));
  CHECK(s.radii[0] == 1.0);
  CHECK(s.centers[1] == Vec3(1.5, -2.25, 3e-3));
  CHECK(s.radii[1] == 0.5);
  CHECK(s.centers[2] == Vec3(-100, 4, 0.5));
  CHECK(s.radii[2] == 0.0);  // a zero radius is allowed
  CHECK(s.centers[3] == Vec3(7, 8, 9));
  CHECK(s.radii[3] == 10.0);
}

void test_exact_values() {
  // Full double precision survives parsing.
  write("0.1 0.30000000000000004 1e-300 1.7976931348623157e308\n");
  const SphereSet s = read_sphere_file(kPath);
  CHECK(s.centers[0].x() == 0.1);
  CHECK(s.centers[0].y() == 0.30000000000000004);
  CHECK(s.centers[0].z() == 1e-300);
  CHECK(s.radii[0] == 1.7976931348623157e308);
}

void test_large_file() {
  std::string text;
  text.reserve(100000 * 24);
  for (int i = 0; i < 100000; ++i) {
    text += std::to_string(i) + " " + std::to_string(i % 7) + " -" + std::to_string(i % 13) + " 0.25\n";
  }
  write(text);
  const SphereSet s = read_sphere_file(kPath);
  CHECK(s.centers.size() == 100000u);
  CHECK(s.centers[99999] == Vec3(99999, 99999 % 7, -(99999 % 13)));
  CHECK(s.radii[12345] == 0.25);
}

void test_errors() {
  const std::string p = kPath;
  expect_error("0 0 0 1\n1 2 3\n", {(p + ":2:").c_str(), "too few", "found 3"});
  expect_error("0 0 0 1\n\n1 2 3 4 5\n", {(p + ":3:").c_str(), "too many", "'5'"});
  expect_error("# c\n0 0 abc 1\n", {(p + ":2:5:").c_str(), "field z", "'abc'", "not a number"});
  expect_error("0 0 0 1x\n", {(p + ":1:").c_str(), "field r", "'1x'", "not a number"});
  expect_error("0 0 0 1\n0 0 0 -1\n", {(p + ":2:").c_str(), "radius", "negative"});
  expect_error("nan 0 0 1\n", {(p + ":1:1:").c_str(), "field x", "not finite"});
  expect_error("0 inf 0 1\n", {(p + ":1:").c_str(), "field y", "not finite"});
  expect_error("0 0 0 1e999\n", {(p + ":1:").c_str(), "out of the range"});
  expect_error("0,0,0,1\n", {(p + ":1:").c_str(), "not a number"});
  expect_error("1 2 3 4\n5 6 7 8 # ok\n9 10 11 # short\n", {(p + ":3:").c_str(), "too few"});
  expect_error("", {p.c_str(), "no spheres"});
  expect_error("# only comments\n\n   \n", {p.c_str(), "no spheres"});
  try {
    (void)read_sphere_file("/nonexistent/spheres.txt");
    CHECK(false);
  } catch (const IoError& e) {  // the system refused the file, not its content
    const std::string m = e.what();
    CHECK(m.find("cannot open sphere file '/nonexistent/spheres.txt'") != std::string::npos);
    CHECK(m.find("No such file or directory") != std::string::npos);
  }
}

void test_write_state_csv() {
  World w;
  w.materials.push_back(Material{});
  w.materials[0].name = "m";
  w.objects.add(Vec3(0.1, -2.0, 1e-20), Vec3(1.0 / 3.0, 0.0, -5.5), 1.0, 0.5, w.materials[0], 0, false,
                kNoGroup);
  w.objects.add(Vec3(3, 4, 5), Vec3::Zero(), 1.0, 0.5, w.materials[0], 0, true, kNoGroup);
  const char* csv = "sphere_file_test.csv";
  write_state_csv(w, csv);
  const std::string text = slurp(csv);
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  CHECK(line == "id,x,y,z,vx,vy,vz");
  std::getline(in, line);
  // Round trip at 17 significant digits.
  double v[6];
  unsigned id = 99;
  CHECK(std::sscanf(line.c_str(), "%u,%lf,%lf,%lf,%lf,%lf,%lf", &id, &v[0], &v[1], &v[2], &v[3], &v[4],
                    &v[5]) == 7);
  CHECK(id == 0u);
  CHECK(v[0] == 0.1 && v[1] == -2.0 && v[2] == 1e-20);
  CHECK(v[3] == 1.0 / 3.0 && v[4] == 0.0 && v[5] == -5.5);
  std::getline(in, line);
  CHECK(line == "1,3,4,5,0,0,0");
  CHECK(!std::getline(in, line));
  std::remove(csv);

  try {
    write_state_csv(w, "/nonexistent/dir/state.csv");
    CHECK(false);
  } catch (const IoError& e) {
    CHECK(message_has_all(e.what(), {"cannot write state CSV '/nonexistent/dir/state.csv'",
                                     "the directory does not exist"}));
  }
}

}  // namespace

int main() {
  RUN_TEST(test_parse);
  RUN_TEST(test_exact_values);
  RUN_TEST(test_large_file);
  RUN_TEST(test_errors);
  RUN_TEST(test_write_state_csv);
  std::remove(kPath);
  return check_exit_code();
}
