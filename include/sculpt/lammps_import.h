// `sculpt import-lammps`: the way back from `export-lammps`. The deck it
// wrote leaves in its folder final.sculpt (id mol type x y z vx vy vz at the
// end of the run) and bonds.sculpt (the bonds left: batom1 batom2 btype);
// atom i + 1 is object i of the exported world and a bond joins the pair of a
// connection, so the world that was exported takes LAMMPS's final positions
// and velocities and keeps the connections whose bonds survived, in their
// order (docs/analysis.md).
#pragma once

#include <sculpt/world.h>

#include <cstddef>
#include <functional>
#include <optional>
#include <string>

namespace sculpt {

/// Largest LAMMPS result file read, bytes (about 20 million atoms of final.sculpt).
inline constexpr std::size_t kMaxLammpsResultBytes = std::size_t(4) << 30;

/// What was read back.
struct LammpsImport {
  std::string final_path;        ///< DIR/final.sculpt
  std::string bonds_path;        ///< DIR/bonds.sculpt ("" when the world has no connections and the file is absent)
  Index atoms = 0;               ///< atoms read (= objects)
  Index bonds_kept = 0;          ///< connections whose bond LAMMPS kept
  Index bonds_broken = 0;        ///< connections whose bond LAMMPS broke (removed)
  long long lammps_steps = 0;    ///< LAMMPS steps of the run (its TIMESTEP at the end)
  double lammps_time = 0.0;      ///< simulated time of the LAMMPS run, s
};

/// Sets `world`, the world export-lammps wrote to `directory`, to the end of
/// the LAMMPS run there: positions and velocities from final.sculpt (its last
/// snapshot), connections whose bond is missing from bonds.sculpt removed
/// (the rest keep their order and parameters), the clock advanced by the
/// LAMMPS run (its TIME item, or its TIMESTEP times the deck's dt), the
/// implicit solver's guess cleared. Contacts LAMMPS made (granular pairs, not
/// bonds) are not kept; sculpt finds them again at its next step. Throws
/// InputError "PATH:LINE: what" for a missing or malformed file, an atom
/// count or id that is not the world's, a bond that is not one of its
/// connections, a number that is not finite, files of two different steps;
/// `world` is unchanged when it throws.
/// `progress` (may be empty) is told the fraction of the files read, now and then.
LammpsImport import_lammps(World& world, const std::string& directory,
                           const std::function<void(double)>& progress = {});

/// Reads one file of the folder: its text (at most `max_bytes`, else it
/// throws InputError), or nullopt when it does not exist and `optional` is
/// set; a missing file that is not optional throws IoError.
using LammpsFileReader =
    std::function<std::optional<std::string>(const std::string& path, const char* what, std::size_t max_bytes, bool optional)>;

/// import_lammps with the files read by `read` (the fuzz target's come from
/// memory; import_lammps's from the disk).
LammpsImport import_lammps(World& world, const std::string& directory, const LammpsFileReader& read,
                           const std::function<void(double)>& progress = {});

}  // namespace sculpt
