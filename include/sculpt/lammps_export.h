// `sculpt export-lammps`: a world as a LAMMPS data file and input deck, for
// runs larger or longer than a desktop holds (`mpirun -np N lmp -in
// DIR/in.sculpt`). Written for the LAMMPS release Debian 12 packages (29 Sep
// 2021): each connection a harmonic bond with its rest length and stiffness
// that fix bond/break removes at sculpt's breaking tension; contacts between
// bodies a granular Hooke law with the combined contact stiffness, damping
// and friction; fixed objects left out of the integration; gravity and drag.
// What that run leaves out of sculpt's model is reported as warnings and
// listed in docs/analysis.md.
#pragma once

#include <sculpt/world.h>

#include <functional>
#include <string>
#include <vector>

namespace sculpt {

/// What to write.
struct LammpsExportOptions {
  std::string source;       ///< the scene or state it came from (named in the files)
  double duration = 0.0;    ///< simulated seconds the deck runs by default; 0: the scene's duration
  long long dump_every = 0; ///< steps between dump snapshots; 0: about 30 a simulated second
  std::function<void(double)> progress;  ///< told the fraction of the data file written, now and then (may be empty)
};

/// What was written.
struct LammpsExport {
  std::string data_path;    ///< DIR/data.sculpt
  std::string input_path;   ///< DIR/in.sculpt
  Index atoms = 0;          ///< objects
  Index bonds = 0;          ///< connections
  int atom_types = 0;       ///< one per (material, fixed) in use
  int bond_types = 0;       ///< one per distinct (rest length, stiffness, tolerance)
  int molecules = 0;        ///< connected pieces (LAMMPS makes no contacts inside one)
  double time_step = 0.0;   ///< s
  long long steps = 0;      ///< the deck's default run length
  std::vector<std::string> warnings;  ///< what this world uses that the LAMMPS run leaves out
};

/// Bond types above this count are refused: LAMMPS checks each type's
/// breaking with a fix of its own (a state re-normalized all over has a rest
/// length per connection; re-normalize it less, or export the scene).
inline constexpr int kMaxLammpsBondTypes = 2000;

/// Writes DIR/data.sculpt and DIR/in.sculpt (DIR is created). Throws
/// InputError naming the file that cannot be written, or what cannot be exported.
LammpsExport export_lammps(const World& world, const std::string& directory, const LammpsExportOptions& options);

}  // namespace sculpt
