#!/usr/bin/env python3
"""`sculpt export-lammps`, run in LAMMPS as a user would run it.

1. An elastic cantilever (the paper's 5 x 5 x 17 bar clamped at one end,
   under gravity, with drag so it settles within the run) exported from its
   scene and run in LAMMPS settles to the tip sag sculpt computes, within 0.5%,
   with every bond kept.
2. A bar broken in sculpt (saved state) keeps its pieces apart once exported:
   no bond joins two pieces, LAMMPS sees as many free pieces as sculpt did,
   and after running on they are still apart and not inside one another.
   The intact bar exported from its scene breaks in LAMMPS (fix bond/break)
   without crashing it.
3. `sculpt import-lammps` reads both runs back: the imported state holds
   LAMMPS's final.sculpt positions and velocities exactly (so the cantilever's
   tip sags as sculpt's did, within the same 0.5%), the broken bar's pieces
   are apart with fewer connections than the intact bar, bonds missing from
   bonds.sculpt are removed, and `run --load`, `render --load` and --export
   take the state. Bad LAMMPS files (truncated, a wrong atom count, a garbage
   or NaN number, an unknown atom or bond, a missing file) are refused with
   exit 1 and a message naming the file and line; this part needs no LAMMPS.
4. The default scene's export run under MPI (`mpirun -np 2 lmp -in
   in.sculpt`, as a user runs it on a cluster) ends as the serial run does:
   the bar's tip at the same height, the same bonds left, and import-lammps
   of both runs gives the same state; neither run warns that the deck's
   communication cutoff is short. Skipped, with a message, when no mpirun is
   on PATH (Debian's lammps depends on mpi-default-bin, which installs
   openmpi-bin).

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


def read_csv_state(path):
    """A --state-out CSV: {atom id (object + 1): (x, y, z, vx, vy, vz)}."""
    with open(path) as f:
        return {int(row['id']) + 1: tuple(float(row[k]) for k in ('x', 'y', 'z', 'vx', 'vy', 'vz'))
                for row in csv.DictReader(f)}


def printed(pattern, text):
    m = re.search(pattern, text, re.M)
    return int(m.group(1)) if m else None


def fake_lammps_results(folder):
    """final.sculpt and bonds.sculpt as LAMMPS writes them, from data.sculpt
    (every atom where it was, moved by +1 mm in z, every bond kept): the
    import's input without running LAMMPS."""
    atoms, bonds = [], []
    section = None
    with open(os.path.join(folder, 'data.sculpt')) as f:
        for line in f:
            s = line.split('#')[0].strip()
            if s in ('Atoms', 'Velocities', 'Bonds'):
                section = s
                continue
            if not s or section is None:
                continue
            v = s.split()
            if section == 'Atoms':
                atoms.append((int(v[0]), int(v[7]), int(v[1]), float(v[2]), float(v[3]), float(v[4]) + 1e-3))
            elif section == 'Bonds':
                bonds.append((int(v[2]), int(v[3]), int(v[1])))
    box = 'ITEM: BOX BOUNDS ss ss ss\n-1 1\n-1 1\n-1 1\n'
    with open(os.path.join(folder, 'final.sculpt'), 'w') as f:
        f.write('ITEM: TIME\n0.5\nITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n%d\n%s' % (len(atoms), box))
        f.write('ITEM: ATOMS id mol type x y z vx vy vz\n')
        for i, mol, t, x, y, z in atoms:
            f.write('%d %d %d %.17g %.17g %.17g 0 0 0.25\n' % (i, mol, t, x, y, z))
    with open(os.path.join(folder, 'bonds.sculpt'), 'w') as f:
        f.write('ITEM: TIMESTEP\n100\nITEM: NUMBER OF ENTRIES\n%d\n%s' % (len(bonds), box))
        f.write('ITEM: ENTRIES c_bonds[1] c_bonds[2] c_bonds[3] \n')
        for a, b, t in bonds:
            f.write('%d %d %d \n' % (a, b, t))
    return atoms, bonds


def edit_file(path, edit):
    with open(path) as f:
        lines = f.read().split('\n')
    with open(path, 'w') as f:
        f.write('\n'.join(edit(lines)))


def test_import_bad_input(sculpt):
    """import-lammps of hand-made LAMMPS results: the values arrive, bad files are refused."""
    with open('bar.toml', 'w') as f:
        f.write(BAR)
    shutil.rmtree('fake', ignore_errors=True)
    r = run([sculpt, 'export-lammps', 'bar.toml', 'fake'])
    check(r.returncode == 0, 'export-lammps writes the folder to import from')
    atoms, bonds = fake_lammps_results('fake')
    r = run([sculpt, 'import-lammps', 'bar.toml', 'fake', '--save', 'fake.state', '--state-out', 'fake.csv'])
    check(r.returncode == 0, 'import-lammps reads hand-made results')
    back = read_csv_state('fake.csv') if r.returncode == 0 else {}
    check(len(back) == 425 and all(back[i][:3] == (x, y, z) and back[i][3:] == (0.0, 0.0, 0.25)
                                   for i, _, _, x, y, z in atoms),
          'every object has final.sculpt\'s position and velocity exactly')
    check(printed(r'^connections: (\d+)', r.stdout) == 3928 and '3928 of 3928 connections kept, 0 broken' in r.stdout,
          'all 3928 bonds listed: all connections kept')
    check('(0.5 s simulated)' in r.stdout and 't = 0.5 s, step 100' in r.stdout, 'the clock goes on by the LAMMPS run')
    r = run([sculpt, 'run', '--load', 'fake.state', '--steps', '1', '--threads', '1'])
    check(r.returncode == 0 and 'final: 3928' in r.stdout, 'run --load continues the imported state')
    shutil.copytree('fake', 'untimed', dirs_exist_ok=True)
    edit_file(os.path.join('untimed', 'final.sculpt'), lambda l: l[2:])  # a dump without ITEM: TIME
    r = run([sculpt, 'import-lammps', 'bar.toml', 'untimed', '--save', 'untimed.state'])
    check(r.returncode == 0 and '(0.004 s simulated)' in r.stdout,
          'without ITEM: TIME the clock is TIMESTEP times the deck\'s dt (100 x 4e-5 s)')

    def refused(name, expect, code=1, args=None):
        if os.path.exists('bad.state'):
            os.remove('bad.state')
        r = run(args or [sculpt, 'import-lammps', 'bar.toml', 'bad', '--save', 'bad.state'])
        message = (r.stderr + r.stdout).strip().split('\n')[-1]
        check(r.returncode == code and re.search(expect, r.stderr + r.stdout) is not None
              and not os.path.exists('bad.state'),
              '%s is refused with exit %d (%s)' % (name, code, message))

    def variant(edit_final=None, edit_bonds=None):
        shutil.rmtree('bad', ignore_errors=True)
        shutil.copytree('fake', 'bad')
        if edit_final:
            edit_file(os.path.join('bad', 'final.sculpt'), edit_final)
        if edit_bonds:
            edit_file(os.path.join('bad', 'bonds.sculpt'), edit_bonds)

    # final.sculpt: the header is 11 lines (TIME, TIMESTEP, NUMBER OF ATOMS, BOX BOUNDS, ATOMS), atom 1 on line 12.
    variant(lambda l: l[:200] + [l[200][:20]])
    refused('a final.sculpt cut inside a line', r'final\.sculpt:201: expected 9 values .*found 4 .*truncated')
    variant(lambda l: l[:200])
    refused('a final.sculpt cut after a line', r'final\.sculpt:200: the file ends after 189 of the 425 atoms')
    variant(lambda l: l[:5] + ['424'] + l[6:-2])
    refused('a wrong atom count', r'final\.sculpt:6: NUMBER OF ATOMS is 424, but the source has 425 objects')
    variant(lambda l: l[:14] + [l[14].replace(l[14].split()[4], '0.0x1', 1)] + l[15:])
    refused('a garbage number', r"final\.sculpt:15: y is '0\.0x1'; expected a finite number")
    variant(lambda l: l[:14] + [l[14].replace(l[14].split()[4], '1e12', 1)] + l[15:])
    refused('a coordinate beyond sculpt\'s bound',
            r"final\.sculpt:15: y is '1e12'; expected a coordinate of magnitude at most 1e9 m")
    variant(lambda l: l[:20] + [' '.join(l[20].split()[:5] + ['nan'] + l[20].split()[6:])] + l[21:])
    refused('a NaN', r"final\.sculpt:21: z is 'nan'; expected a finite number")
    variant(lambda l: l[:11] + ['426' + l[11][1:]] + l[12:])
    refused('an atom id beyond the source', r'final\.sculpt:12: atom id 426 is not one of the source\'s objects')
    variant(lambda l: l[:12] + ['1' + l[12][1:]] + l[13:])
    refused('an atom listed twice', r'final\.sculpt:13: atom id 1 again \(first on line 12\)')
    variant(edit_bonds=lambda l: l[:9] + ['1 425 1 '] + l[10:])
    refused('a bond the source does not have', r'bonds\.sculpt:10: a bond between atoms 1 and 425, which no connection')
    variant(edit_bonds=lambda l: ['ITEM: TIMESTEP', '99'] + l[2:])
    refused('bonds of another step', r'bonds\.sculpt:2: the bonds of step 99, but .*final\.sculpt:4 is of step 100')
    variant()
    os.remove(os.path.join('bad', 'final.sculpt'))
    refused('a missing final.sculpt', r"cannot open LAMMPS final state 'bad/final\.sculpt': No such file")
    variant()
    os.remove(os.path.join('bad', 'bonds.sculpt'))
    refused('a missing bonds.sculpt', r"cannot open LAMMPS bond list 'bad/bonds\.sculpt': No such file")
    with open('small.toml', 'w') as f:
        f.write(BAR.replace('counts = [17, 5, 5]', 'counts = [16, 5, 5]'))
    variant()
    refused('results of another source', r'final\.sculpt:6: NUMBER OF ATOMS is 425, but the source has 400',
            args=[sculpt, 'import-lammps', 'small.toml', 'bad', '--save', 'bad.state'])
    refused('no --save', r'--save', 2, [sculpt, 'import-lammps', 'bar.toml', 'bad'])
    refused('a missing folder', r'no_such_dir', 2,
            [sculpt, 'import-lammps', 'bar.toml', 'no_such_dir', '--save', 'bad.state'])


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
    # Back into sculpt: the imported state is LAMMPS's final state.
    r = run([sculpt, 'import-lammps', 'bar.toml', 'bar_lammps', '--save', 'bar_back.state',
             '--state-out', 'bar_back.csv'])
    check(r.returncode == 0, 'import-lammps reads the cantilever back')
    back = read_csv_state('bar_back.csv') if r.returncode == 0 else {}
    check(len(back) == 425 and all(back[i] == tuple(theirs[i][k] for k in ('x', 'y', 'z', 'vx', 'vy', 'vz'))
                                   for i in theirs),
          'every imported position and velocity is final.sculpt\'s')
    sag_back = sum(back[i][2] for i in tip) / len(tip) if back else 0.0
    check(sag_back == sag_lammps and abs(sag_back - sag_sculpt) / abs(sag_sculpt) < 0.005,
          'the imported tip sags %.6f mm, as in LAMMPS and within 0.5%% of sculpt' % (1e3 * sag_back))
    check('3928 of 3928 connections kept, 0 broken in LAMMPS' in r.stdout, 'the import keeps every bond')
    r = run([sculpt, 'run', '--load', 'bar_back.state', '--duration', '0.01', '--threads', '1',
             '--state-out', 'bar_more.csv'])
    check(r.returncode == 0 and 'final: 3928' in r.stdout, 'run --load continues the imported cantilever')
    more = read_csv_state('bar_more.csv') if r.returncode == 0 else {}
    sag_more = sum(more[i][2] for i in tip) / len(tip) if more else 0.0
    check(abs(sag_more - sag_back) < 1e-4 * abs(sag_back) + 1e-7,
          'and it stays where LAMMPS left it (tip %.6f mm after 10 ms more)' % (1e3 * sag_more))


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
    # Back into sculpt: the pieces stay apart, the connections are LAMMPS's bonds.
    shutil.rmtree('intact_lammps', ignore_errors=True)
    r = run([sculpt, 'export-lammps', 'brittle.toml', 'intact_lammps', '--duration', '0.05'])
    intact = printed(r'^bonds: (\d+)', r.stdout)
    check(r.returncode == 0 and intact is not None, 'the intact bar has %s connections' % intact)
    # The intact bar broken in LAMMPS itself: fix bond/break's bonds are connections removed.
    r = run([lmp, '-in', 'in.sculpt', '-log', 'none'], cwd='intact_lammps')
    check(r.returncode == 0, 'LAMMPS runs the intact brittle bar (and breaks bonds without crashing)')
    with open(os.path.join('intact_lammps', 'bonds.sculpt')) if r.returncode == 0 else open(os.devnull) as f:
        text = f.read()
    kept = len([l for l in text.split('ITEM: ENTRIES')[-1].split('\n')[1:] if l.strip()]) if text else 0
    check(intact is not None and 0 < kept < intact, 'LAMMPS broke %s of its bonds' % (intact - kept if intact else None))
    r = run([sculpt, 'import-lammps', 'brittle.toml', 'intact_lammps', '--save', 'intact_back.state'])
    check(r.returncode == 0 and printed(r'^connections: (\d+)', r.stdout) == kept
          and ('%d of %d connections kept, %d broken in LAMMPS' % (kept, intact, intact - kept)) in r.stdout,
          'imported back, it has the %d connections of the bonds left' % kept)
    r = run([sculpt, 'run', '--load', 'intact_back.state', '--steps', '10', '--threads', '1'])
    check(r.returncode == 0, 'run --load continues the bar LAMMPS broke')
    r = run([sculpt, 'import-lammps', 'broken.state', 'broken_lammps', '--save', 'broken_back.state',
             '--state-out', 'broken_back.csv'])
    check(r.returncode == 0, 'import-lammps reads the broken bar back')
    back_pieces = printed(r'^components: (\d+)', r.stdout)
    back_connections = printed(r'^connections: (\d+)', r.stdout)
    check(back_pieces == len(after) and back_pieces >= sculpt_pieces,
          'the imported bar is in %s pieces, as LAMMPS left it (%d)' % (back_pieces, len(after)))
    check(back_connections == len(left) and intact is not None and back_connections < intact,
          'its %s connections are the %d bonds left, fewer than the intact bar\'s %s' % (
              back_connections, len(left), intact))
    back = read_csv_state('broken_back.csv') if r.returncode == 0 else {}
    check(len(back) == len(final) and all(back[i][:3] == (final[i]['x'], final[i]['y'], final[i]['z']) for i in final),
          'the imported positions are final.sculpt\'s')
    r = run([sculpt, 'run', '--load', 'broken_back.state', '--steps', '1', '--threads', '1', '--export',
             'broken_back.obj'])
    check(r.returncode == 0 and printed(r'^components: (\d+)', r.stdout) == back_pieces,
          'run --load continues it in its %s pieces' % back_pieces)
    skin = printed(r'skin written to broken_back\.obj \(\d+ vertices, \d+ triangles, (\d+) pieces\)', r.stdout)
    with open('broken_back.obj') if os.path.exists('broken_back.obj') else open(os.devnull) as f:
        faces = sum(1 for line in f if line.startswith('f '))
    check(skin is not None and skin >= back_pieces and faces > 100,
          '--export writes its skin (%s pieces, %d triangles)' % (skin, faces))
    r = run([sculpt, 'render', '--load', 'broken_back.state', '--out', 'broken_back.png', '--size', '320x180'])
    if r.returncode == 0:
        with open('broken_back.png', 'rb') as f:
            check(f.read(8) == b'\x89PNG\r\n\x1a\n', 'render --load draws the imported state')
    else:
        print('note: render --load could not draw here (no OSMesa context?): ' + r.stderr.strip()[-200:])
    # A bond LAMMPS broke is a connection removed: drop every bond of one free atom.
    shutil.rmtree('cut_lammps', ignore_errors=True)
    shutil.copytree('broken_lammps', 'cut_lammps')
    loner = max(free)
    gone = [b for b in left if loner in b]
    edit_file(os.path.join('cut_lammps', 'bonds.sculpt'),
              lambda l: [x for x in l if not (x.strip() and x[0].isdigit() and loner in map(int, x.split()[:2])
                                              and len(x.split()) == 3)])
    edit_file(os.path.join('cut_lammps', 'bonds.sculpt'),
              lambda l: l[:3] + [str(len(left) - len(gone))] + l[4:])
    r = run([sculpt, 'import-lammps', 'broken.state', 'cut_lammps', '--save', 'cut_back.state'])
    check(r.returncode == 0 and printed(r'^connections: (\d+)', r.stdout) == len(left) - len(gone)
          and ('%d broken in LAMMPS' % len(gone)) in r.stdout
          and printed(r'^components: (\d+)', r.stdout) == len(after) + 1,
          'the %d bonds missing from bonds.sculpt are removed: atom %d is a piece of its own' % (len(gone), loner))


def mpi_command(mpirun, n):
    """mpirun -np N, with what Open MPI needs to run as root and on a machine of fewer cores."""
    cmd = [mpirun, '-np', str(n)]
    r = subprocess.run([mpirun, '--version'], capture_output=True, text=True)
    if 'Open MPI' in r.stdout + r.stderr:
        cmd += ['--oversubscribe'] + (['--allow-run-as-root'] if os.geteuid() == 0 else [])
    return cmd


def test_mpi(sculpt, lmp, steps=3000):
    mpirun = shutil.which('mpirun')
    if not mpirun:
        print('skipped the MPI run: no mpirun on PATH; apt-get install openmpi-bin')
        return
    scene = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'assets', 'scenes', 'default.toml')
    runs = {'serial': [lmp], 'mpi': mpi_command(mpirun, 2) + [lmp]}
    for name, cmd in runs.items():
        folder = 'default_' + name
        shutil.rmtree(folder, ignore_errors=True)
        r = run([sculpt, 'export-lammps', scene, folder])
        check(r.returncode == 0, 'export-lammps writes the default scene (%s)' % name)
        r = run(cmd + ['-in', 'in.sculpt', '-log', 'none', '-var', 'steps', str(steps)], cwd=folder)
        check(r.returncode == 0, '%s runs the default scene\'s deck' % ' '.join(os.path.basename(c) for c in cmd))
        procs = printed(r'^Loop time of \S+ on (\d+) procs', r.stdout)
        check(procs == (2 if name == 'mpi' else 1), 'the %s run ran on %s processes' % (name, procs))
        check('Communication cutoff' not in r.stdout + r.stderr,
              'LAMMPS finds the deck\'s communication cutoff long enough for its bonds (%s)' % name)
        r = run([sculpt, 'import-lammps', scene, folder, '--save', folder + '.state', '--state-out', folder + '.csv'])
        check(r.returncode == 0, 'import-lammps reads the %s run back' % name)
        runs[name] = {'atoms': read_dump(os.path.join(folder, 'final.sculpt')),
                      'back': read_csv_state(folder + '.csv') if r.returncode == 0 else {},
                      'kept': re.search(r'\d+ of \d+ connections kept, \d+ broken in LAMMPS', r.stdout)}
        with open(os.path.join(folder, 'bonds.sculpt')) as f:
            entries = f.read().split('ITEM: ENTRIES')[1].split('\n')[1:]
        runs[name]['bonds'] = sorted(tuple(map(int, l.split())) for l in entries if l.strip())
    serial, mpi = runs['serial'], runs['mpi']
    tip = [i for i in range(1, 426) if (i - 1) % 17 == 16]  # the bar's free end (its first 425 objects)
    height = {name: sum(r['atoms'][i]['z'] for i in tip) / len(tip) for name, r in runs.items()}
    moved = abs(height['serial'] - 0.1)  # the bar's centre starts at z = 0.1 m
    print('default scene, %d steps: tip at %.9f mm serial, %.9f mm on 2 MPI processes (moved %.3f mm)' % (
        steps, 1e3 * height['serial'], 1e3 * height['mpi'], 1e3 * moved))
    check(moved > 1e-4, 'the default bar\'s tip moves in LAMMPS (%.3g mm)' % (1e3 * moved))
    check(abs(height['mpi'] - height['serial']) < 1e-6 * moved,
          'the MPI run\'s tip is where the serial run\'s is (%.3g m apart)' % abs(height['mpi'] - height['serial']))
    check(len(mpi['atoms']) == len(serial['atoms']) == 587 and
          max(abs(mpi['atoms'][i][k] - serial['atoms'][i][k]) for i in serial['atoms'] for k in ('x', 'y', 'z')) < 1e-9,
          'every atom of the MPI run ends within 1 nm of the serial run\'s')
    check(mpi['bonds'] == serial['bonds'] and len(serial['bonds']) > 4000,
          'the MPI run keeps the serial run\'s bonds (%d and %d)' % (len(mpi['bonds']), len(serial['bonds'])))
    check(serial['kept'] is not None and mpi['kept'] is not None and serial['kept'].group(0) == mpi['kept'].group(0),
          'import-lammps reports the same connections for both runs (%s)' % (mpi['kept'].group(0) if mpi['kept'] else None))
    check(len(mpi['back']) == len(serial['back']) == 587 and
          all(mpi['back'][i] == tuple(mpi['atoms'][i][k] for k in ('x', 'y', 'z', 'vx', 'vy', 'vz')) for i in mpi['atoms']) and
          max(abs(mpi['back'][i][k] - serial['back'][i][k]) for i in serial['back'] for k in range(3)) < 1e-9,
          'the MPI run imported is its final.sculpt exactly and within 1 nm of the serial run imported')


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
    test_import_bad_input(sculpt)
    lmp = shutil.which('lmp') or shutil.which('lmp_serial')
    if not lmp:
        print('skipped: no LAMMPS binary (lmp or lmp_serial) on PATH; apt-get install lammps')
        return 1 if failures else 77
    test_cantilever(sculpt, lmp)
    test_fractured(sculpt, lmp)
    test_mpi(sculpt, lmp)
    print('%d failure(s)' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
