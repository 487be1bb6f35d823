// The names tables (names.h): every name of the vicinity methods, integrators
// and schedules round-trips, and the scene loader and the command line accept
// exactly the names of the table and print them back, so an enumerator added
// as one row of its table is known everywhere (and checked here) at once.
#include <sculpt/errors.h>
#include <sculpt/names.h>
#include <sculpt/scene_loader.h>

#include <set>
#include <string>

#include "check.h"
#include "run_command.h"

using namespace sculpt;

namespace {

// A small scene with `key = "name"` in [world].
std::string scene_with(const std::string& key, const std::string& name) {
  return "[world]\n" + key + " = \"" + name + "\"\nduration = 0.001\n"
         "[[material]]\nname = \"m\"\ndensity = 1000.0\nstiffness = 1000.0\n"
         "[[block]]\ncounts = [2, 2, 2]\nspacing = 0.01\nradius = 0.006\n";
}

template <class Enum>
void check_table() {
  std::set<std::string> seen;
  for (const EnumName<Enum>& row : EnumNames<Enum>::kRows) {
    CHECK(name_of(row.value) == std::string(row.name));
    CHECK(parse_name<Enum>(row.name) == row.value);
    CHECK(seen.insert(row.name).second);  // names are unique
    CHECK(name_choices<Enum>().find(row.name) != std::string::npos);
  }
  CHECK(names_of<Enum>().size() == seen.size());
  CHECK(!parse_name<Enum>("no-such-name").has_value());
  CHECK(!parse_name<Enum>("").has_value());
}

void test_tables_round_trip() {
  check_table<VicinityMethod>();
  check_table<Integrator>();
  check_table<PairSchedule>();
  CHECK(name_choices<VicinityMethod>() == "half, median or brute");
  CHECK(name_choices<PairSchedule>("and") == "balanced and partitioned");
  CHECK(split_rule_of(VicinityMethod::kMedian) == SplitRule::kMedian);
  CHECK(split_rule_of(VicinityMethod::kHalf) == SplitRule::kHalf);
}

void test_scene_loader_takes_every_name() {
  for (const EnumName<Integrator>& row : EnumNames<Integrator>::kRows) {
    CHECK(load_scene_text(scene_with("integrator", row.name), "t.toml").settings.integrator == row.value);
  }
  for (const EnumName<VicinityMethod>& row : EnumNames<VicinityMethod>::kRows) {
    CHECK(load_scene_text(scene_with("vicinity", row.name), "t.toml").settings.vicinity == row.value);
  }
  try {
    (void)load_scene_text(scene_with("integrator", "verlet"), "t.toml");
    CHECK(false);
  } catch (const InputError& e) {
    CHECK(message_has_all(e.what(), {"t.toml:2:", "world.integrator", "\"verlet\""}));
    for (const std::string& name : names_of<Integrator>()) {
      CHECK(std::string(e.what()).find("\"" + name + "\"") != std::string::npos);
    }
  }
}

void test_command_line_takes_every_name() {
  for (const std::string& name : names_of<Integrator>()) {
    const CommandResult r = run_sculpt("run --steps 2 --threads 1 --integrator " + name);
    CHECK(r.status == 0);
    CHECK_CONTAINS(r.out, "integrator: " + name);
  }
  for (const std::string& name : names_of<VicinityMethod>()) {
    const CommandResult r = run_sculpt("run --steps 2 --threads 1 --vicinity " + name);
    CHECK(r.status == 0);
    CHECK_CONTAINS(r.out, "vicinity: " + name);
  }
  for (const std::string& name : names_of<PairSchedule>()) {
    CHECK(run_sculpt("run --steps 2 --threads 2 --schedule " + name).status == 0);
  }
  const CommandResult bad = run_sculpt("run --steps 2 --integrator verlet");
  CHECK(bad.status == 2);
  CHECK_CONTAINS(bad.out, "verlet");
  const CommandResult help = run_sculpt("run --help");
  CHECK_CONTAINS(help.out, name_choices<Integrator>());
  CHECK_CONTAINS(help.out, name_choices<VicinityMethod>());
}

}  // namespace

int main() {
  RUN_TEST(test_tables_round_trip);
  RUN_TEST(test_scene_loader_takes_every_name);
  RUN_TEST(test_command_line_takes_every_name);
  return check_exit_code();
}
