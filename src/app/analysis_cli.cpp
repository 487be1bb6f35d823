// The run log and ParaView options of `run`, `sculpt plot`, `sculpt
// export-lammps` and `sculpt import-lammps` (src/app/analysis_cli.h,
// docs/analysis.md).
#include "analysis_cli.h"

#include "bench.h"
#include "mesh_cli.h"
#include "progress.h"

#include <sculpt/lammps_export.h>
#include <sculpt/lammps_import.h>
#include <sculpt/sphere_file.h>
#include <sculpt/state_file.h>
#include <sculpt/errors.h>
#include <sculpt/frame_every.h>
#include <sculpt/output_file.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace sculpt {

void add_analysis_options(CLI::App& run, AnalysisCliOptions& o) {
  CLI::Option* log = run.add_option("--log", o.log,
                                    "Write a run log (CSV: time, step, energies, connections, created, broken, "
                                    "components, largest strain, phase ms) to FILE; `sculpt plot FILE` draws it");
  run.add_option("--log-every", o.log_every, "Steps between run log rows (default 100)")
      ->check(CLI::Range(1LL, 1000000000000LL))
      ->needs(log);
  CLI::Option* vtk = run.add_option("--vtk", o.vtk,
                                    "Write a ParaView time series to DIR: run.pvd and frame_NNNNNN.vtu (objects as "
                                    "points with velocity, material, fixed, component, strain, load; connections as "
                                    "lines with their tension); DIR is created");
  run.add_option("--vtk-every", o.vtk_every, "Steps between VTK frames (default: about 30 a simulated second)")
      ->check(CLI::Range(1LL, 1000000000000LL))
      ->needs(vtk);
}

RunOutputs::RunOutputs(const AnalysisCliOptions& o) : m_vtk_every_option(o.vtk_every) {
  if (!o.log.empty()) m_log = std::make_unique<RunLog>(o.log, o.log_every ? *o.log_every : kDefaultLogEvery);
  if (!o.vtk.empty()) m_vtk = std::make_unique<VtkSeries>(o.vtk);
}

RunOutputs::~RunOutputs() = default;

WorkerPool* RunOutputs::frame_pool(const Stepper& stepper) {
  // The observer is told between steps, on the thread that steps: the
  // stepper's pool is idle then, and the frame's work may run on it.
  m_pool = const_cast<WorkerPool*>(&stepper.pool());
  return m_pool;
}

void RunOutputs::start(const World& world, const Stepper& stepper, double time_step) {
  m_vtk_every = m_vtk_every_option ? *m_vtk_every_option : default_frame_every(time_step);
  m_pool = frame_pool(stepper);
  if (m_log) m_log->record(world, stepper);
  if (m_vtk) m_vtk->write(world, m_pool);
}

void RunOutputs::after_step(const World& world, const Stepper& stepper) {
  if (m_log && m_log->due(world)) m_log->record(world, stepper);
  if (m_vtk && world.step_count % m_vtk_every == 0) m_vtk->write(world, frame_pool(stepper));
}

void RunOutputs::finish(const World& world, const Stepper& stepper) {
  if (m_log) m_log->finish(world, stepper);
  if (m_vtk) {
    if (m_vtk->last_step() != world.step_count) m_vtk->write(world, frame_pool(stepper));
    m_vtk->finish();
  }
  if (m_key_vtk) m_key_vtk->finish();  // T's frames only: no last frame of its own
}

std::string RunOutputs::vtk_frame(const World& world) {
  VtkSeries* series = m_vtk.get();
  if (!series) {
    if (!m_key_vtk) m_key_vtk = std::make_unique<VtkSeries>(kDefaultVtkDirectory);
    series = m_key_vtk.get();
  }
  series->write(world, m_pool);
  return series->frame_path(series->frames() - 1);
}

void RunOutputs::print_summary(std::FILE* out) const {
  if (m_log) {
    std::fprintf(out, "run log: %lld rows written to %s (every %lld steps)\n", m_log->rows(),
                 m_log->path().c_str(), m_log->every());
  }
  if (m_vtk) {
    std::fprintf(out, "vtk: %lld frames written to %s (every %lld steps; open %s in ParaView)\n", m_vtk->frames(),
                 m_vtk->directory().c_str(), m_vtk_every, m_vtk->collection_path().c_str());
  }
  if (m_key_vtk) {
    std::fprintf(out, "vtk: %lld frames of the T key written to %s (open %s in ParaView)\n", m_key_vtk->frames(),
                 m_key_vtk->directory().c_str(), m_key_vtk->collection_path().c_str());
  }
}

// --- sculpt plot -------------------------------------------------------------

namespace {

// The gnuplot script of a run log: four panels over simulated time.
void write_plot_script(const std::string& script, const std::string& log, const std::string& png_name,
                       std::size_t rows) {
  std::ostringstream f;
  const std::string data = std::filesystem::absolute(log).string();
  std::string quoted = "\"";
  for (char ch : data) quoted += ch == '"' || ch == '\\' ? std::string("\\") + ch : std::string(1, ch);
  quoted += "\"";
  const char* style = rows > 1 ? "lines" : "points";
  f << "# The run log " << log << ", drawn by `sculpt plot` (to redraw: `gnuplot "
    << std::filesystem::path(script).filename().string() << "` in this folder).\n"
    << "set terminal pngcairo size 1400,900 font \"sans,10\"\n"
    << "set output \"" << png_name << "\"\n"
    << "set datafile separator \",\"\n"
    << "data = " << quoted << "\n"
    << "set grid\nset key top right\nset xlabel \"simulated time (s)\"\n"
    << "set multiplot layout 2,2 title \"sculpt run log: " << std::filesystem::path(log).filename().string()
    << "\"\n"
    << "set title \"energy\"\nset ylabel \"J\"\n"
    << "plot data using \"time_s\":\"kinetic_J\" with " << style << " lw 2 title \"kinetic\", \\\n"
    << "     data using \"time_s\":\"elastic_J\" with " << style << " lw 2 title \"elastic\", \\\n"
    << "     data using \"time_s\":(column(\"kinetic_J\")+column(\"elastic_J\")) with " << style
    << " lw 1 dt 2 title \"kinetic + elastic\"\n"
    << "set title \"connections and pieces\"\nset ylabel \"count\"\nset y2label \"pieces\"\n"
    << "set y2tics\nset ytics nomirror\n"
    << "plot data using \"time_s\":\"connections\" with " << style << " lw 2 title \"connections\", \\\n"
    << "     data using \"time_s\":\"created\" with " << style << " title \"created (total)\", \\\n"
    << "     data using \"time_s\":\"broken\" with " << style << " title \"broken (total)\", \\\n"
    << "     data using \"time_s\":\"components\" axes x1y2 with " << style << " lw 2 title \"pieces (right)\"\n"
    << "unset y2tics\nunset y2label\nset ytics mirror\n"
    << "set title \"largest strain (L - l) / l\"\nset ylabel \"strain\"\n"
    << "plot data using \"time_s\":\"largest_strain\" with " << style << " lw 2 title \"largest |strain|, signed\"\n"
    << "set title \"wall time per step\"\nset ylabel \"ms\"\n"
    << "plot data using \"time_s\":\"vicinity_ms\" with " << style << " title \"vicinity\", \\\n"
    << "     data using \"time_s\":\"forces_ms\" with " << style << " title \"forces\", \\\n"
    << "     data using \"time_s\":\"integrate_ms\" with " << style << " title \"integrate\", \\\n"
    << "     data using \"time_s\":\"step_ms\" with " << style << " lw 2 title \"whole step\"\n"
    << "unset multiplot\n";
  if (!f) throw IoError("cannot write the gnuplot script '" + script + "'");
  write_output_file(script, f.str(), "gnuplot script");
}

}  // namespace

PlotCommand::PlotCommand(CLI::App& app) {
  m_command = app.add_subcommand("plot", "Draw a run log (`run --log FILE`) to PNG with gnuplot");
  m_command->add_option("log", m_log, "The run log (CSV)")->required()->check(CLI::ExistingFile);
  m_command->add_option("--out", m_out, "PNG to write (default: the log's name with .png); the gnuplot "
                                        "script goes beside it with .gp");
}

bool PlotCommand::selected() const { return m_command && m_command->parsed(); }

int PlotCommand::run() {
  const std::vector<RunLogRow> rows = read_run_log(m_log);  // InputError: not a run log
  if (rows.empty()) throw InputError(m_log + ": the run log has no rows to draw");
  const std::filesystem::path png = m_out.empty() ? std::filesystem::path(m_log).replace_extension(".png")
                                                  : std::filesystem::path(m_out);
  if (png.extension() != ".png") throw InputError("--out " + png.string() + ": expected a .png file name");
  const std::filesystem::path script = std::filesystem::path(png).replace_extension(".gp");
  write_plot_script(script.string(), m_log, png.filename().string(), rows.size());
  int status = 0;
  switch (run_gnuplot(script.string(), &status)) {
    case GnuplotResult::kDrawn:
      std::printf("drew %s (%zu rows of %s; script %s)\n", png.string().c_str(), rows.size(), m_log.c_str(),
                  script.string().c_str());
      return 0;
    case GnuplotResult::kNotFound:
      std::fprintf(stderr, "error: gnuplot not found on PATH (install gnuplot-nox); the script is %s\n",
                   script.string().c_str());
      return 1;
    case GnuplotResult::kFailed:
      break;
  }
  std::fprintf(stderr, "error: gnuplot failed (status %d) on %s\n", status, script.string().c_str());
  return 1;
}

// --- sculpt export-lammps ------------------------------------------------------

ExportLammpsCommand::ExportLammpsCommand(CLI::App& app) {
  m_command = app.add_subcommand("export-lammps",
                                 "Write a scene or saved state as a LAMMPS data file and input deck (DIR/data.sculpt, "
                                 "DIR/in.sculpt) to run the same material in LAMMPS, e.g. on a cluster");
  m_command->add_option("source", m_source, "Scene (TOML), mesh file, or state file (`run --save`)")
      ->required()
      ->check(CLI::ExistingFile);
  m_command->add_option("dir", m_directory, "Directory to write to (created)")->required();
  m_command->add_option("--duration", m_duration, "Simulated seconds the deck runs (default: the scene's duration)")
      ->check(CLI::PositiveNumber);
  m_command->add_option("--dump-every", m_dump_every, "Steps between dump snapshots (default: about 30 a simulated second)")
      ->check(CLI::Range(1LL, 1000000000000LL));
}

bool ExportLammpsCommand::selected() const { return m_command && m_command->parsed(); }

namespace {

// The world of export-lammps's SOURCE, and import-lammps's: a state file
// (it starts with its magic), else a scene or mesh, loaded as `run` loads
// them. `outputs` names what the command will write (checked first).
World load_lammps_source(const std::string& path, MeshCliOptions outputs, std::vector<Surface>& surfaces,
                         std::string& name) {
  std::string scene = path;
  {
    std::ifstream in(path, std::ios::binary);
    char magic[8] = {};
    in.read(magic, sizeof magic);
    if (in.gcount() == 8 && std::string(magic, 8) == "SCULPTST") {
      outputs.load = path;
      scene.clear();
    }
  }
  return load_run_world(scene, outputs, surfaces, name);
}

}  // namespace

int ExportLammpsCommand::run() {
  std::vector<Surface> surfaces;
  std::string name;
  const World world = load_lammps_source(m_source, MeshCliOptions{}, surfaces, name);
  LammpsExportOptions options;
  options.source = name;
  options.duration = m_duration;
  options.dump_every = m_dump_every;
  ProgressLine line;  // on a terminal only (progress.h)
  options.progress = [&line](double f) {
    if (line.due()) line.show("writing the data file: %3.0f%%", 100.0 * f);
  };
  const LammpsExport e = export_lammps(world, m_directory, options);
  line.clear();
  std::printf("source: %s\n", name.c_str());
  std::printf("atoms: %u in %d pieces (molecules), %d atom types\n", e.atoms, e.molecules, e.atom_types);
  std::printf("bonds: %u of %d bond types\n", e.bonds, e.bond_types);
  std::printf("time step: %.6g s, %lld steps by default\n", e.time_step, e.steps);
  std::printf("wrote %s and %s\n", e.data_path.c_str(), e.input_path.c_str());
  std::printf("run it: cd %s && lmp -in in.sculpt   (or mpirun -np N lmp -in in.sculpt)\n", m_directory.c_str());
  for (const std::string& w : e.warnings) std::fprintf(stderr, "warning: the LAMMPS run leaves out %s\n", w.c_str());
  return 0;
}

// --- sculpt import-lammps ------------------------------------------------------

ImportLammpsCommand::ImportLammpsCommand(CLI::App& app) {
  m_command = app.add_subcommand("import-lammps",
                                 "Read the results of an export-lammps deck run in LAMMPS (DIR/final.sculpt, "
                                 "DIR/bonds.sculpt) back into the exported source and save it as a state file, "
                                 "for `run --load`, `render --load` and --export");
  m_command->add_option("source", m_source, "The scene (TOML), mesh file or state file that was exported")
      ->required()
      ->check(CLI::ExistingFile);
  m_command->add_option("dir", m_directory, "The folder export-lammps wrote and LAMMPS ran in")
      ->required()
      ->check(CLI::ExistingDirectory);
  m_command->add_option("--save", m_save, "State file to write: LAMMPS's final positions and velocities, the "
                                          "connections whose bonds survived")
      ->required();
  m_command->add_option("--state-out", m_state_out, "Also write the imported state as CSV (id,x,y,z,vx,vy,vz)");
}

bool ImportLammpsCommand::selected() const { return m_command && m_command->parsed(); }

int ImportLammpsCommand::run() {
  MeshCliOptions outputs;
  outputs.save = m_save;  // checked before the source is loaded
  std::vector<Surface> surfaces;
  std::string name;
  World world = load_lammps_source(m_source, outputs, surfaces, name);
  const Index connections_before = world.connections.size();
  ProgressLine line;  // on a terminal only (progress.h)
  const LammpsImport r = import_lammps(world, m_directory, [&line](double f) {
    if (line.due()) line.show("reading the LAMMPS results: %3.0f%%", 100.0 * f);
  });
  line.clear();
  save_state(m_save, world, surfaces, world.settings.dt);
  if (!m_state_out.empty()) write_state_csv(world, m_state_out);
  std::printf("source: %s\n", name.c_str());
  std::printf("read %s: %u atoms at LAMMPS step %lld (%.6g s simulated)\n", r.final_path.c_str(), r.atoms,
              r.lammps_steps, r.lammps_time);
  if (!r.bonds_path.empty()) {
    std::printf("read %s: %u of %u connections kept, %u broken in LAMMPS\n", r.bonds_path.c_str(), r.bonds_kept,
                connections_before, r.bonds_broken);
  }
  std::printf("connections: %u\n", world.connections.size());
  std::printf("components: %u\n", count_components(world));
  std::printf("state saved to %s (t = %.6g s, step %llu)\n", m_save.c_str(), world.time,
              static_cast<unsigned long long>(world.step_count));
  if (!m_state_out.empty()) std::printf("state written to %s\n", m_state_out.c_str());
  return 0;
}

}  // namespace sculpt
