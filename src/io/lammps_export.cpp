// A world as a LAMMPS data file and input deck (include/sculpt/lammps_export.h;
// docs/analysis.md). The deck follows the one that ran the project's lattice
// in LAMMPS side by side with sculpt to the same static sag: atom_style
// hybrid sphere bond, harmonic bonds (E = K (r - r0)^2, so K = k / 2),
// fix bond/break per bond type at r0 + t / k (sculpt's k (L - l) > t), and
// no contacts inside one connected piece (neigh_modify exclude
// molecule/intra), since the lattice's overlapping neighbours are bonded,
// nor between bonded atoms (special_bonds 0 0 0).
#include <sculpt/lammps_export.h>

#include <sculpt/errors.h>
#include <sculpt/frame_every.h>
#include <sculpt/output_file.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <system_error>
#include <tuple>

namespace sculpt {
namespace {

constexpr double kPi = 3.14159265358979323846;

// x rounded to 30 bits of mantissa (about 9 digits): lattice rest lengths
// computed from rotated positions differ in their last bits, and should share a type.
double quantize(double x) {
  if (!std::isfinite(x) || x == 0.0) return x;
  int e = 0;
  const double m = std::frexp(x, &e);
  return std::ldexp(std::round(std::ldexp(m, 30)), e - 30);
}

// Contact parameters an object brings (as combine_contact reads them) and its drag.
struct TypeInfo {
  Index material = 0;
  bool fixed = false;
  Index first = 0;  // its first object: the values below are this one's
  double stiffness = 0, damping = 0, friction = 0, tolerance = 0, drag = 0;
};

struct BondType {
  double rest, stiffness, tolerance;
};


}  // namespace

LammpsExport export_lammps(const World& world, const std::string& directory, const LammpsExportOptions& options) {
  namespace fs = std::filesystem;
  const ObjectStore& o = world.objects;
  const ConnectionStore& c = world.connections;
  const Index n = o.size();
  if (n == 0) throw InputError("nothing to export: the world has no objects");
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (!fs::is_directory(directory)) {
    throw IoError("cannot write the LAMMPS files to '" + directory + "': " +
                     (ec ? ec.message() : std::string("it exists and is not a directory")));
  }
  LammpsExport out;
  out.data_path = (fs::path(directory) / "data.sculpt").string();
  out.input_path = (fs::path(directory) / "in.sculpt").string();
  out.atoms = n;
  out.bonds = c.size();

  // Atom types: one per (material, fixed) in use, in that order.
  std::map<std::pair<Index, bool>, int> type_of;
  for (Index i = 0; i < n; ++i) type_of.emplace(std::make_pair(o.material[i], o.fixed[i] != 0), 0);
  std::vector<TypeInfo> types;
  for (auto& [key, id] : type_of) {
    id = static_cast<int>(types.size()) + 1;
    TypeInfo t;
    t.material = key.first;
    t.fixed = key.second;
    types.push_back(t);
  }
  std::vector<int> atom_type(n);
  std::vector<bool> seen(types.size(), false);
  bool mixed_type = false, grouped_free = false;
  for (Index i = 0; i < n; ++i) {
    const int id = type_of.at({o.material[i], o.fixed[i] != 0});
    atom_type[i] = id;
    TypeInfo& t = types[id - 1];
    const double values[5] = {o.stiffness[i], o.bond_damping[i], o.friction[i], o.tolerance[i], o.drag[i]};
    if (!seen[id - 1]) {
      seen[id - 1] = true;
      t.first = i;
      std::tie(t.stiffness, t.damping, t.friction, t.tolerance, t.drag) =
          std::make_tuple(values[0], values[1], values[2], values[3], values[4]);
    } else if (values[0] != t.stiffness || values[1] != t.damping || values[2] != t.friction ||
               values[3] != t.tolerance || values[4] != t.drag) {
      mixed_type = true;
    }
    if (!o.fixed[i] && o.group[i] != kNoGroup) grouped_free = true;
  }
  out.atom_types = static_cast<int>(types.size());

  // Molecules: connected pieces; a fixed object joins the piece of its first
  // connected free neighbour (a clamp is part of its bar), or is one of its own.
  std::vector<std::int32_t> piece;
  Index pieces = label_components(world, piece);
  for (Index k = 0; k < c.size(); ++k) {
    const Index a = c.a[k], b = c.b[k];
    if (piece[a] == -1 && piece[b] >= 0) piece[a] = -2 - piece[b];  // provisional: stays negative
    if (piece[b] == -1 && piece[a] >= 0) piece[b] = -2 - piece[a];
  }
  for (Index i = 0; i < n; ++i) {
    if (piece[i] == -1) {
      piece[i] = static_cast<std::int32_t>(pieces++);
    } else if (piece[i] < -1) {
      piece[i] = -2 - piece[i];
    }
  }
  out.molecules = static_cast<int>(pieces);

  // Bond types: one per distinct (rest length, stiffness, tolerance).
  std::map<std::tuple<double, double, double>, int> bond_type_of;
  std::vector<BondType> bond_types;
  std::vector<int> bond_type(c.size());
  bool damped = false, rough = false;
  for (Index k = 0; k < c.size(); ++k) {
    const auto key = std::make_tuple(quantize(c.rest_length[k]), quantize(c.stiffness[k]), quantize(c.tolerance[k]));
    auto [it, added] = bond_type_of.emplace(key, static_cast<int>(bond_types.size()) + 1);
    if (added) bond_types.push_back({c.rest_length[k], c.stiffness[k], c.tolerance[k]});  // its first bond's values
    bond_type[k] = it->second;
    damped = damped || c.damping[k] > 0.0;
    rough = rough || c.friction[k] > 0.0;
  }
  out.bond_types = static_cast<int>(bond_types.size());
  if (out.bond_types > kMaxLammpsBondTypes) {
    throw InputError("cannot export " + std::to_string(c.size()) + " connections of " +
                     std::to_string(out.bond_types) + " distinct rest lengths, stiffnesses and tolerances: LAMMPS "
                     "checks each bond type's breaking with a fix of its own (at most " +
                     std::to_string(kMaxLammpsBondTypes) + " are written); export the scene, or a state "
                     "re-normalized in fewer places");
  }

  // The step: the scene's when explicit and within the stability bound, else the auto step.
  const double auto_dt = auto_time_step(world);
  const double limit = world.settings.dt_safety > 0.0 ? auto_dt / world.settings.dt_safety : auto_dt;
  out.time_step = world.settings.dt > 0.0 && world.settings.dt <= limit ? world.settings.dt : auto_dt;
  const double duration = options.duration > 0.0 ? options.duration : world.settings.duration;
  out.steps = std::max<long long>(1, std::llround(duration / out.time_step));
  const long long dump_every = options.dump_every > 0 ? options.dump_every : default_frame_every(out.time_step);

  // What the LAMMPS run leaves out, for what this world uses.
  if (damped) out.warnings.push_back("bond damping: LAMMPS's harmonic bonds are undamped, so vibrations ring longer "
                                     "(drag still applies; static shapes are the same)");
  if (rough) out.warnings.push_back("the friction of connections: LAMMPS's bonds resist stretching only");
  bool sticky = false;
  for (const TypeInfo& a : types) {
    for (const TypeInfo& b : types) {
      if (!(a.fixed && b.fixed) && std::min(a.tolerance, b.tolerance) > 0.0) sticky = true;
    }
  }
  if (sticky) out.warnings.push_back("sticky contacts: contacts made during the LAMMPS run only push, where sculpt's "
                                     "(tolerance > 0) hold until stretched by t / k; contacts present now are bonds "
                                     "and do stick");
  if (mixed_type) out.warnings.push_back("per-object contact parameters: objects of one material differ in them or in "
                                         "drag, and each LAMMPS atom type takes those of its first object");
  if (grouped_free) out.warnings.push_back("rigid groups: LAMMPS makes contacts between members of one group unless "
                                           "they are one connected piece");
  if (world.settings.integrator == Integrator::kForwardEuler) {
    out.warnings.push_back("forward Euler: the scene's integrator; LAMMPS integrates with velocity Verlet");
  }
  if (world.settings.integrator == Integrator::kImplicitEuler) {
    out.warnings.push_back("the implicit step: LAMMPS integrates explicitly (velocity Verlet), so the deck uses the "
                           "explicit stable step, and the numerical damping of the implicit step is absent");
  }
  if (world.settings.floor.enabled) {
    out.warnings.push_back("the floor: not written (a LAMMPS wall/gran fix would stand for it)");
  }
  bool plastic = false;
  for (const Material& m : world.materials) plastic = plastic || (m.flow_rate > 0.0 && std::isfinite(m.yield_strain));
  if (plastic) {
    out.warnings.push_back("plastic flow: LAMMPS's bonds keep their rest lengths, so the material springs back "
                           "where sculpt's clay keeps its shape");
  }

  // --- the data file ---------------------------------------------------------
  Vec3 lo = o.position[0], hi = o.position[0];
  double max_radius = 0.0;
  for (Index i = 0; i < n; ++i) {
    lo = lo.cwiseMin(o.position[i]);
    hi = hi.cwiseMax(o.position[i]);
    max_radius = std::max(max_radius, o.radius[i]);
  }
  {
    OutputFile f(out.data_path, "LAMMPS data file");
    f.print( "LAMMPS data file written by sculpt export-lammps from %s (t = %.17g s, step %llu)\n\n",
                 options.source.c_str(), world.time, static_cast<unsigned long long>(world.step_count));
    f.print( "%u atoms\n%d atom types\n%u bonds\n%d bond types\n\n", n, out.atom_types, c.size(),
                 std::max(1, out.bond_types));
    const double margin = 2.0 * max_radius + 1e-6;
    for (int a = 0; a < 3; ++a) {
      f.print( "%.17g %.17g %clo %chi\n", lo[a] - margin, hi[a] + margin, "xyz"[a], "xyz"[a]);
    }
    // Progress by lines: each atom twice (Atoms, Velocities), each bond once.
    const double lines = 2.0 * n + c.size();
    const auto report = [&](double done) {
      if (options.progress) options.progress(done / lines);
    };
    // hybrid sphere bond: id type x y z diameter density molecule
    f.print( "\nAtoms # hybrid\n\n");
    for (Index i = 0; i < n; ++i) {
      if ((i & 0xFFFF) == 0) report(i);
      const double diameter = 2.0 * o.radius[i];
      const double density = o.mass[i] / (kPi / 6.0 * diameter * diameter * diameter);
      f.print( "%u %d %.17g %.17g %.17g %.17g %.17g %d\n", i + 1, atom_type[i], o.position[i].x(),
                   o.position[i].y(), o.position[i].z(), diameter, density, piece[i] + 1);
    }
    f.print( "\nVelocities\n\n");
    for (Index i = 0; i < n; ++i) {
      if ((i & 0xFFFF) == 0) report(double(n) + i);
      f.print( "%u %.17g %.17g %.17g 0 0 0\n", i + 1, o.velocity[i].x(), o.velocity[i].y(), o.velocity[i].z());
    }
    if (c.size() > 0) {
      f.print( "\nBonds\n\n");
      for (Index k = 0; k < c.size(); ++k) {
        if ((k & 0xFFFF) == 0) report(2.0 * n + k);
        f.print( "%u %d %u %u\n", k + 1, bond_type[k], c.a[k] + 1, c.b[k] + 1);
      }
    }
    f.commit();
  }

  // --- the input deck --------------------------------------------------------
  double longest = 2.0 * max_radius;
  for (const BondType& b : bond_types) {
    const bool breaks = std::isfinite(b.tolerance) && b.stiffness > 0.0;
    longest = std::max(longest, breaks ? b.rest + b.tolerance / b.stiffness : 1.5 * b.rest);
  }
  const double skin = 0.35 * max_radius;
  OutputFile f(out.input_path, "LAMMPS input deck");
  f.print(
               "# LAMMPS input deck written by sculpt export-lammps from %s (docs/analysis.md).\n"
               "# %u objects in %d pieces, %u connections; for the LAMMPS release of 29 Sep 2021 and later.\n"
               "#   cd DIR && lmp -in in.sculpt [-var steps N] [-var dt S] [-var dump_every N]\n"
               "#   cd DIR && mpirun -np 4 lmp -in in.sculpt\n"
               "# Writes dump.sculpt (id mol type x y z vx vy vz every dump_every steps), final.sculpt\n"
               "# (the same at the end) and bonds.sculpt (the bonds left at the end: batom1 batom2 btype);\n"
               "#   sculpt import-lammps SOURCE DIR --save OUT.state reads them back.\n",
               options.source.c_str(), n, out.molecules, c.size());
  if (!out.warnings.empty()) {
    f.print( "# Left out of sculpt's model for this scene:\n");
    for (const std::string& w : out.warnings) f.print( "#   - %s\n", w.c_str());
  }
  f.print(
               "variable dir index .\n"
               "variable steps index %lld\n"
               "variable dt index %.17g\n"
               "variable dump_every index %lld\n"
               "units si\n"
               "atom_style hybrid sphere bond\n"
               "atom_modify map array\n"
               "boundary s s s\n"
               "newton off\n"
               "comm_modify vel yes cutoff %.9g\n"
               // Bonded pairs get no contact (as in sculpt, where a connected pair
               // never does); 1-3 and 1-4 pairs are inside one piece, excluded
               // anyway. With weights 1 (or 0 1 1), LAMMPS 29 Sep 2021 crashes
               // once fix bond/break breaks a bond.
               "special_bonds lj/coul 0 0 0\n"
               "read_data ${dir}/data.sculpt\n",
               // A hair over: LAMMPS warns when the cutoff is below 1.5 r0 + skin of
               // an unbreakable bond type, which the 9 digits would round down.
               out.steps, out.time_step, dump_every, (longest + skin) * (1.0 + 1e-7));
  // Bonds: K = k / 2 (LAMMPS's harmonic energy has no 1/2).
  f.print( "bond_style harmonic\n");
  if (bond_types.empty()) f.print( "bond_coeff 1 0 0\n");
  for (std::size_t t = 0; t < bond_types.size(); ++t) {
    f.print( "bond_coeff %zu %.17g %.17g\n", t + 1, 0.5 * bond_types[t].stiffness, bond_types[t].rest);
  }
  // Contacts: Hooke's law with sculpt's combined stiffness, damping along the
  // normal in N s/m (damping velocity) and Coulomb friction.
  f.print( "pair_style granular\n");
  for (std::size_t a = 0; a < types.size(); ++a) {
    for (std::size_t b = a; b < types.size(); ++b) {
      const TypeInfo& A = types[a];
      const TypeInfo& B = types[b];
      const double k = A.stiffness + B.stiffness > 0.0 ? 2.0 * A.stiffness * B.stiffness / (A.stiffness + B.stiffness) : 0.0;
      const double eta = A.damping + B.damping > 0.0 ? 2.0 * A.damping * B.damping / (A.damping + B.damping) : 0.0;
      const double mu = std::sqrt(A.friction * B.friction);
      f.print( "pair_coeff %zu %zu hooke %.17g %.17g tangential linear_nohistory 1.0 %.17g damping velocity\n",
                   a + 1, b + 1, k, eta, mu);
    }
  }
  f.print( "neighbor %.9g bin\nneigh_modify delay 0 every 1 check yes exclude molecule/intra all", skin);
  for (std::size_t a = 0; a < types.size(); ++a) {
    for (std::size_t b = a; b < types.size(); ++b) {
      if (types[a].fixed && types[b].fixed) f.print( " exclude type %zu %zu", a + 1, b + 1);
    }
  }
  f.print( "\n");
  std::string free_types, fixed_types;
  for (std::size_t t = 0; t < types.size(); ++t) {
    std::string& list = types[t].fixed ? fixed_types : free_types;
    list += ' ';
    list += std::to_string(t + 1);
  }
  // Fixed objects feel no force and move with their velocity (0 unless moved by hand), as in sculpt.
  f.print( "group mobile %s%s\n", free_types.empty() ? "empty" : "type", free_types.c_str());
  f.print( "group held %s%s\n", fixed_types.empty() ? "empty" : "type", fixed_types.c_str());
  f.print( "fix integ mobile nve/sphere\nfix kinematic held nve/noforce\n");
  double max_drag = 0.0;
  for (const TypeInfo& t : types) {
    if (!t.fixed) max_drag = std::max(max_drag, t.drag);
  }
  if (max_drag > 0.0) {
    f.print( "fix drag mobile viscous %.17g", max_drag);
    for (std::size_t t = 0; t < types.size(); ++t) {
      if (!types[t].fixed && types[t].drag != max_drag) f.print( " scale %zu %.17g", t + 1, types[t].drag / max_drag);
    }
    f.print( "\n");
  }
  const Vec3 g = world.settings.gravity;
  if (g.norm() > 0.0) {
    f.print( "fix gravity mobile gravity %.17g vector %.17g %.17g %.17g\n", g.norm(), g.x() / g.norm(),
                 g.y() / g.norm(), g.z() / g.norm());
  }
  // Breaking: r > r0 + t / k is sculpt's tension k (L - l) > t.
  for (std::size_t t = 0; t < bond_types.size(); ++t) {
    const BondType& b = bond_types[t];
    if (std::isfinite(b.tolerance) && b.stiffness > 0.0) {
      f.print( "fix break%zu all bond/break 1 %zu %.17g\n", t + 1, t + 1, b.rest + b.tolerance / b.stiffness);
    }
  }
  f.print(
               "timestep ${dt}\n"
               "compute bonds all property/local batom1 batom2 btype\n"
               "thermo_style custom step time atoms bonds ke pe\n"
               "thermo %lld\n"
               "dump frames all custom ${dump_every} ${dir}/dump.sculpt id mol type x y z vx vy vz\n"
               "dump_modify frames sort id time yes format float %%.17g\n"
               "dump bonds all local ${steps} ${dir}/bonds.sculpt c_bonds[1] c_bonds[2] c_bonds[3]\n"
               "dump_modify bonds delay ${steps}\n"
               "run ${steps}\n"
               "write_dump all custom ${dir}/final.sculpt id mol type x y z vx vy vz modify sort id time yes format float %%.17g\n",
               std::max<long long>(1, out.steps / 20));
  f.commit();
  return out;
}

}  // namespace sculpt
