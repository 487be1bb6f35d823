#!/usr/bin/env python3
"""`sculpt export-lammps`, run in LAMMPS as a user would run it.

1. An elastic cantilever (the paper's 5 x 5 x 17 bar clamped at one end,
   under gravity, with drag so it settles within the run) exported from its
   scene and run in LAMMPS settles to the tip sag sculpt computes, within 0.5%,
   with every bond kept.
2. A bar broken in sculpt (saved state) keeps its pieces apart once exported:
   no bond joins two pieces, LAMMPS sees as many free pieces as sculpt did,
   and after running on they are still apart and not inside one another.

Exits 77 (skipped) when no LAMMPS binary (lmp, lmp_serial) is on PATH.

  lammps_test.py SCULPT_BINARY WORK_DIR
"""
import csv
import math
import os
import re
import shutil
import subprocess
import sys

BAR = """
# An elastic cantilever: 17 x 5 x 5 objects at 1 cm, its -x end layer fixed.
[world]
integrator = "symplectic"
dt = 4e-5
gravity = [0.0, 0.0, -9.81]
duration = 1.0

[[material]]
name = "elastic"
density = 1000.0
stiffness = 5000.0
bond_damping = 0.3
drag = 0.02
tolerance = 4.0

[[block]]
material = "elastic"
counts = [17, 5, 5]
spacing = 0.01
radius = 0.0055
center = [0.08, 0.0, 0.0]
fixed_faces = ["-x"]
"""

BRITTLE = """
# A brittle bar clamped at one end under ten times gravity: it breaks.
[world]
integrator = "symplectic"
dt = 4e-5
gravity = [0.0, 0.0, -98.1]

[[material]]
name = "brittle"
stiffness = 5000.0
bond_damping = 0.3
drag = 0.001
tolerance = 1.0

[[block]]
counts = [10, 3, 3]
spacing = 0.01
radius = 0.0055
fixed_faces = ["-x"]
"""

failures = []


def check(cond, what):
    print(('ok   ' if cond else 'FAIL ') + what)
    if not cond:
        failures.append(what)


def run(cmd, cwd=None):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        print(r.stdout[-3000:], r.stderr[-3000:], file=sys.stderr)
    return r


def read_dump(path):
    """The last snapshot of a LAMMPS custom dump: {id: {column: value}}."""
    with open(path) as f:
        lines = f.read().split('\n')
    start = max(i for i, l in enumerate(lines) if l.startswith('ITEM: ATOMS'))
    cols = lines[start].split()[2:]
    atoms = {}
    for line in lines[start + 1:]:
        if line.strip():
            v = line.split()
            atoms[int(v[0])] = dict(zip(cols, map(float, v)))
    return atoms


def read_data(path):
    """Atoms (id -> (type, molecule)) and bonds [(a, b)] of a data file."""
    atoms, bonds, section = {}, [], None
    with open(path) as f:
        for line in f:
            s = line.split('#')[0].strip()
            if s in ('Atoms', 'Velocities', 'Bonds'):
                section = s
                continue
            if not s or section is None:
                continue
            v = s.split()
            if section == 'Atoms':
                atoms[int(v[0])] = (int(v[1]), int(v[7]))
            elif section == 'Bonds':
                bonds.append((int(v[2]), int(v[3])))
    return atoms, bonds


def held_types(deck):
    with open(deck) as f:
        m = re.search(r'^group held (.*)$', f.read(), re.M)
    words = m.group(1).split()
    return set() if words[0] == 'empty' else set(map(int, words[1:]))


def pieces(free, bonds):
    """Connected pieces of the free atoms over the bonds between free atoms."""
    parent = {i: i for i in free}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for a, b in bonds:
        if a in parent and b in parent:
            parent[find(a)] = find(b)
    groups = {}
    for i in free:
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def test_cantilever(sculpt, lmp):
    with open('bar.toml', 'w') as f:
        f.write(BAR)
    r = run([sculpt, 'run', 'bar.toml', '--threads', '1', '--state-out', 'bar_sculpt.csv'])
    check(r.returncode == 0, 'sculpt runs the cantilever')
    shutil.rmtree('bar_lammps', ignore_errors=True)
    r = run([sculpt, 'export-lammps', 'bar.toml', 'bar_lammps'])
    check(r.returncode == 0, 'export-lammps writes the cantilever')
    check('atoms: 425' in r.stdout and 'bonds: 3928 of 3 bond types' in r.stdout, 'export summary counts')
    check('bond damping' in r.stderr, 'the export warns that bond damping is left out')
    r = run([lmp, '-in', 'in.sculpt', '-log', 'none'], cwd='bar_lammps')
    check(r.returncode == 0, 'LAMMPS runs the exported deck')
    with open('bar_sculpt.csv') as f:
        mine = {int(row['id']) + 1: float(row['z']) for row in csv.DictReader(f)}
    theirs = read_dump(os.path.join('bar_lammps', 'final.sculpt'))
    tip = [i for i in mine if (i - 1) % 17 == 16]  # the free end layer, x index 16
    check(len(tip) == 25 and len(theirs) == 425, 'tip layer and dump complete')
    sag_sculpt = sum(mine[i] for i in tip) / len(tip)  # the layer starts at z = 0
    sag_lammps = sum(theirs[i]['z'] for i in tip) / len(tip)
    rel = abs(sag_lammps - sag_sculpt) / abs(sag_sculpt)
    print('tip sag: sculpt %.6f mm, LAMMPS %.6f mm, relative difference %.2e' % (
        1e3 * sag_sculpt, 1e3 * sag_lammps, rel))
    check(sag_sculpt < -1e-3, 'the bar sags by millimetres under gravity')
    check(rel < 0.005, 'LAMMPS settles to the same tip sag within 0.5%')
    speed = max(math.sqrt(a['vx'] ** 2 + a['vy'] ** 2 + a['vz'] ** 2) for a in theirs.values())
    check(speed < 1e-4, 'the LAMMPS bar has settled (largest speed %.2g m/s)' % speed)
    with open(os.path.join('bar_lammps', 'bonds.sculpt')) as f:
        n = int(f.read().split('ITEM: NUMBER OF ENTRIES')[1].split()[0])
    check(n == 3928, 'no bond broke in LAMMPS (%d left)' % n)


def test_fractured(sculpt, lmp):
    with open('brittle.toml', 'w') as f:
        f.write(BRITTLE)
    r = run([sculpt, 'run', 'brittle.toml', '--duration', '0.05', '--threads', '1', '--save', 'broken.state'])
    check(r.returncode == 0, 'sculpt breaks the brittle bar')
    m = re.search(r'^components: (\d+)', r.stdout, re.M)
    sculpt_pieces = int(m.group(1)) if m else 0
    check(sculpt_pieces >= 2, 'the bar broke into %d pieces' % sculpt_pieces)
    shutil.rmtree('broken_lammps', ignore_errors=True)
    r = run([sculpt, 'export-lammps', 'broken.state', 'broken_lammps', '--duration', '0.02'])
    check(r.returncode == 0, 'export-lammps writes the broken state')
    atoms, bonds = read_data(os.path.join('broken_lammps', 'data.sculpt'))
    held = held_types(os.path.join('broken_lammps', 'in.sculpt'))
    free = [i for i, (t, _) in atoms.items() if t not in held]
    free_set = set(free)
    check(all(atoms[a][1] == atoms[b][1] for a, b in bonds if a in free_set and b in free_set),
          'no bond joins free objects of two molecules')
    before = pieces(free, bonds)
    check(len(before) == sculpt_pieces, 'the export has sculpt\'s %d free pieces (%d)' % (sculpt_pieces, len(before)))
    check(len({atoms[p[0]][1] for p in before}) == len(before), 'each piece its own molecule')
    r = run([lmp, '-in', 'in.sculpt', '-log', 'none'], cwd='broken_lammps')
    check(r.returncode == 0, 'LAMMPS runs the broken state')
    with open(os.path.join('broken_lammps', 'bonds.sculpt')) as f:
        text = f.read().split('ITEM: ENTRIES')[1].split('\n')[1:]
    left = [tuple(map(int, l.split()[:2])) for l in text if l.strip()]
    after = pieces(free, left)
    check(len(after) >= len(before), 'LAMMPS keeps the pieces apart (%d pieces after)' % len(after))
    final = read_dump(os.path.join('broken_lammps', 'final.sculpt'))
    closest = min(math.dist((final[a]['x'], final[a]['y'], final[a]['z']), (final[b]['x'], final[b]['y'], final[b]['z']))
                  for p in before for q in before if p is not q for a in p for b in q)
    check(closest > 0.005, 'no piece inside another at the end (closest %.4f m)' % closest)


def test_bad_input(sculpt):
    """Refusals need no LAMMPS: they are checked first."""
    with open('bar.toml', 'w') as f:
        f.write(BAR)
    r = run([sculpt, 'export-lammps', 'no_such.toml', 'out'])
    check(r.returncode == 2 and 'no_such.toml' in r.stdout + r.stderr, 'a missing source is refused (exit 2)')
    with open('a_file', 'w') as f:
        f.write('x')
    r = run([sculpt, 'export-lammps', 'bar.toml', 'a_file'])
    check(r.returncode == 1 and "cannot write the LAMMPS files to 'a_file'" in r.stderr,
          'a file as the directory is refused (exit 1)')
    with open('bad.toml', 'w') as f:
        f.write('[[material]]\nname = "m"\n[[block]]\ncounts = [0, 1, 1]\n')
    r = run([sculpt, 'export-lammps', 'bad.toml', 'bad_out'])
    check(r.returncode == 1 and 'bad.toml:4' in r.stderr, 'a bad scene is refused with its line')
    with open('cut.state', 'wb') as f:
        f.write(b'SCULPTST\x01\x00')
    r = run([sculpt, 'export-lammps', 'cut.state', 'cut_out'])
    check(r.returncode == 1 and 'cut.state' in r.stderr, 'a truncated state file is refused')


def main():
    sculpt, work = os.path.abspath(sys.argv[1]), sys.argv[2]
    os.makedirs(work, exist_ok=True)
    os.chdir(work)
    test_bad_input(sculpt)
    lmp = shutil.which('lmp') or shutil.which('lmp_serial')
    if not lmp:
        print('skipped: no LAMMPS binary (lmp or lmp_serial) on PATH; apt-get install lammps')
        return 1 if failures else 77
    test_cantilever(sculpt, lmp)
    test_fractured(sculpt, lmp)
    print('%d failure(s)' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
