#!/usr/bin/env python3
"""The ParaView series of `sculpt run --vtk`, read as ParaView would.

Runs a bar struck by a moving block (fixed objects, contacts made, a piece
apart), then checks with xml.etree that run.pvd and every frame_NNNNNN.vtu
are well-formed VTK XML: the collection lists every frame at its simulated
time; each frame has as many points as objects and as many line cells as the
run log says there were connections at that step; every array has its
declared length (the byte count in its header included); the last frame's
positions and velocities are the final state's. When VTK's own Python module
is installed, its XML reader must read the frames to the same counts.
Sessions (a headless key script, and the same script in a window on SDL's
offscreen driver) write the series and the log too, and the T key adds a
frame at its step: the frames' steps, the log's rows and the T frame's
content are checked, and the window's files must equal the headless ones;
without --vtk, T's frames (and only they) go to sculpt-vtk/.

  vtk_test.py SCULPT_BINARY WORK_DIR
"""
import base64
import csv
import os
import shutil
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET

SCENE = """
[world]
integrator = "symplectic"
dt = 1e-4
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "clay"
stiffness = 2000.0
bond_damping = 0.05
tolerance = 2.0

[[material]]
name = "hammer"
density = 4000.0
stiffness = 2000.0
tolerance = 0.0

[[block]]
material = "clay"
counts = [8, 3, 3]
spacing = 0.01
radius = 0.0055
fixed_faces = ["-x"]

[[block]]
material = "hammer"
counts = [2, 2, 2]
spacing = 0.01
radius = 0.0055
center = [0.02, 0.0, 0.03]
velocity = [0.0, 0.0, -3.0]
"""

TYPES = {'Float64': ('d', 8), 'Float32': ('f', 4), 'Int32': ('i', 4), 'Int64': ('q', 8),
         'UInt8': ('B', 1), 'UInt64': ('Q', 8)}
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print('FAIL:', what, file=sys.stderr)


def decode(array, header_type):
    """Values of a binary DataArray; checks the byte count in its header."""
    hfmt, hsize = TYPES[header_type]
    raw = base64.b64decode(''.join(array.text.split()), validate=True)
    (nbytes,) = struct.unpack('<' + hfmt, raw[:hsize])
    check(nbytes == len(raw) - hsize, '%s: header says %d bytes, has %d' % (
        array.get('Name'), nbytes, len(raw) - hsize))
    fmt, size = TYPES[array.get('type')]
    return struct.unpack('<%d%s' % (nbytes // size, fmt), raw[hsize:hsize + nbytes])


def main():
    sculpt, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    os.chdir(work)
    with open('strike.toml', 'w') as f:
        f.write(SCENE)
    shutil.rmtree('strike_vtk', ignore_errors=True)
    run = subprocess.run([sculpt, 'run', 'strike.toml', '--steps', '205', '--threads', '2',
                          '--vtk', 'strike_vtk', '--vtk-every', '20', '--log', 'strike_log.csv',
                          '--log-every', '20', '--state-out', 'strike_state.csv'],
                         capture_output=True, text=True)
    print(run.stdout)
    check(run.returncode == 0, 'run exit %d: %s' % (run.returncode, run.stderr))
    check('vtk: 12 frames written to strike_vtk' in run.stdout, 'summary line')
    objects = 72 + 8
    with open('strike_log.csv') as f:
        log = list(csv.DictReader(f))
    with open('strike_state.csv') as f:
        state = list(csv.DictReader(f))

    # The collection: every frame, in order of time, at the log's times.
    pvd = ET.parse(os.path.join('strike_vtk', 'run.pvd')).getroot()
    check(pvd.tag == 'VTKFile' and pvd.get('type') == 'Collection', 'pvd root')
    sets = pvd.findall('./Collection/DataSet')
    check(len(sets) == 12, 'pvd lists %d frames, not 12' % len(sets))
    check(len(log) == 12, 'log has %d rows' % len(log))
    times = [float(s.get('timestep')) for s in sets]
    check(times == sorted(times) and len(set(times)) == len(times), 'frame times increase')
    for k, s in enumerate(sets):
        check(s.get('file') == 'frame_%06d.vtu' % k, 'frame %d file name' % k)
        check(abs(times[k] - float(log[k]['time_s'])) < 1e-12, 'frame %d time vs log' % k)

    contacts_seen = False
    for k, s in enumerate(sets):
        root = ET.parse(os.path.join('strike_vtk', s.get('file'))).getroot()
        check(root.get('type') == 'UnstructuredGrid', 'frame %d type' % k)
        header = root.get('header_type', 'UInt32')
        grid = root.find('UnstructuredGrid')
        tv = [a for a in grid.findall('./FieldData/DataArray') if a.get('Name') == 'TimeValue']
        check(len(tv) == 1 and abs(float(tv[0].text) - times[k]) < 1e-12, 'frame %d TimeValue' % k)
        piece = grid.find('Piece')
        n, m = int(piece.get('NumberOfPoints')), int(piece.get('NumberOfCells'))
        check(n == objects, 'frame %d: %d points, not %d' % (k, n, objects))
        check(m == int(log[k]['connections']), 'frame %d: %d cells, the log says %s' % (
            k, m, log[k]['connections']))
        arrays = {}
        for part, count in (('PointData', n), ('CellData', m), ('Points', n), ('Cells', None)):
            for a in piece.find(part).findall('DataArray'):
                values = decode(a, header)
                comps = int(a.get('NumberOfComponents', '1'))
                arrays[(part, a.get('Name'))] = values
                if count is not None:
                    check(len(values) == count * comps, 'frame %d %s/%s: %d values, not %d' % (
                        k, part, a.get('Name'), len(values), count * comps))
        for name in ('velocity', 'radius', 'material', 'fixed', 'component', 'strain', 'load'):
            check(('PointData', name) in arrays, 'frame %d lacks point array %s' % (k, name))
        for name in ('tension', 'strain', 'kind'):
            check(('CellData', name) in arrays, 'frame %d lacks cell array %s' % (k, name))
        conn = arrays[('Cells', 'connectivity')]
        offs = arrays[('Cells', 'offsets')]
        types = arrays[('Cells', 'types')]
        check(len(conn) == 2 * m and len(offs) == m and len(types) == m, 'frame %d cell arrays' % k)
        check(all(t == 3 for t in types), 'frame %d: every cell a VTK_LINE' % k)
        check(list(offs) == list(range(2, 2 * m + 1, 2)), 'frame %d offsets' % k)
        check(all(0 <= i < n for i in conn), 'frame %d connectivity in range' % k)
        check(sum(arrays[('PointData', 'fixed')]) == 9, 'frame %d: 9 fixed objects' % k)
        check(set(arrays[('PointData', 'material')]) == {0, 1}, 'frame %d materials' % k)
        comp = arrays[('PointData', 'component')]
        check(max(comp) + 1 == int(log[k]['components']), 'frame %d: components vs log' % k)
        check(all(comp[i] == -1 for i in range(n) if arrays[('PointData', 'fixed')][i]), 'fixed: -1')
        contacts_seen = contacts_seen or 2 in arrays[('CellData', 'kind')]
        if k == len(sets) - 1:  # the last frame is the final state
            pos = arrays[('Points', 'position')]
            vel = arrays[('PointData', 'velocity')]
            worst = max(abs(pos[3 * i + a] - float(state[i]['xyz'[a]])) +
                        abs(vel[3 * i + a] - float(state[i]['v' + 'xyz'[a]]))
                        for i in range(n) for a in range(3))
            check(worst < 1e-9, 'last frame vs final state: %g' % worst)
    check(contacts_seen, 'the strike made contacts (kind 2) in some frame')

    try:
        import vtk  # optional: VTK's own reader, when python3-vtk9 is installed
    except ImportError:
        print('VTK Python module not installed: checked with xml.etree only')
    else:
        for k, s in enumerate(sets):
            r = vtk.vtkXMLUnstructuredGridReader()
            r.SetFileName(os.path.join('strike_vtk', s.get('file')))
            r.Update()
            g = r.GetOutput()
            check(g.GetNumberOfPoints() == objects, 'vtk reader: points of frame %d' % k)
            check(g.GetNumberOfCells() == int(log[k]['connections']), 'vtk reader: cells of frame %d' % k)
            check(g.GetPointData().GetArray('velocity').GetNumberOfTuples() == objects, 'vtk velocity')
            check(g.GetCellData().GetArray('tension').GetNumberOfTuples() == g.GetNumberOfCells(), 'vtk tension')
        print('VTK %s reader read all %d frames' % (vtk.vtkVersion.GetVTKVersion(), len(sets)))

    # Sessions: a headless script, then the same in a window (SDL's offscreen
    # driver), take --vtk and --log, and the T key adds a frame at its step.
    with open('keys.txt', 'w') as f:
        f.write('0.00305 t down\n0.00305 t up\n0.005 end\n')

    def frame_step(path):
        grid = ET.parse(path).getroot().find('UnstructuredGrid')
        return [int(a.text) for a in grid.findall('./FieldData/DataArray') if a.get('Name') == 'step']

    def log_physics(path):  # the rows without the wall-clock columns
        with open(path) as f:
            return [{k: v for k, v in row.items() if not k.endswith('_ms')} for row in csv.DictReader(f)]

    sessions = {}
    for mode in (['--headless'], ['--window', '--ratio', '1']):
        name = mode[0][2:]
        out_dir, out_log = 'sess_vtk_' + name, 'sess_log_' + name + '.csv'
        shutil.rmtree(out_dir, ignore_errors=True)
        env = dict(os.environ, SDL_VIDEODRIVER='offscreen')
        r = subprocess.run([sculpt, 'run', 'strike.toml', '--script', 'keys.txt'] + mode +
                           ['--vtk', out_dir, '--vtk-every', '20', '--log', out_log, '--log-every', '20',
                            '--record', 'rec_' + name + '.txt'],
                           capture_output=True, text=True, env=env)
        if name == 'window' and r.returncode == 3:
            print('no window could be opened: skipped the window session')
            continue
        check(r.returncode == 0, '%s session with --vtk and --log: exit %d %s' % (name, r.returncode, r.stderr))
        check('vtk frame written: %s/frame_000002.vtu' % out_dir in r.stdout, '%s: T wrote frame 2: %s' % (
            name, r.stdout))
        check('run log: 4 rows written to %s (every 20 steps)' % out_log in r.stdout, '%s: log summary' % name)
        check('vtk: 5 frames written to %s' % out_dir in r.stdout, '%s: vtk summary' % name)
        sets = ET.parse(os.path.join(out_dir, 'run.pvd')).getroot().findall('./Collection/DataSet')
        steps = []
        for s in sets:
            steps += frame_step(os.path.join(out_dir, s.get('file')))
        # Frames every 20 steps, the T frame at the first step boundary at or after 3.05 ms, the end.
        check(steps == [0, 20, 31, 40, 50], '%s: frames at steps %s' % (name, steps))
        check([s.get('file') for s in sets] == ['frame_%06d.vtu' % k for k in range(5)], '%s: frame files' % name)
        times = [float(s.get('timestep')) for s in sets]
        check(len(times) == 5 and abs(times[2] - 31e-4) < 1e-12, '%s: the T frame at t = 3.1 ms: %s' % (name, times))
        v_frame = ET.parse(os.path.join(out_dir, 'frame_000002.vtu')).getroot()
        piece = v_frame.find('UnstructuredGrid/Piece')
        check(int(piece.get('NumberOfPoints')) == objects, '%s: the T frame has every object' % name)
        vel = decode([a for a in piece.find('PointData').findall('DataArray') if a.get('Name') == 'velocity'][0],
                     v_frame.get('header_type', 'UInt32'))
        check(min(vel[2::3]) < -2.0, '%s: the T frame shows the hammer falling (vz %g)' % (name, min(vel[2::3])))
        rows = log_physics(out_log)
        check([int(row['step']) for row in rows] == [0, 20, 40, 50], '%s: log rows at steps %s' % (
            name, [row['step'] for row in rows]))
        check(all(float(row['kinetic_J']) > 0 for row in rows), '%s: the log has the moving hammer' % name)
        with open('rec_' + name + '.txt') as f:
            recorded = [line.split('#')[0].split() for line in f if line.strip() and not line.startswith('#')]
        check([e[1:] for e in recorded[:2]] == [['t', 'down'], ['t', 'up']], '%s: T recorded: %s' % (name, recorded))
        with open(os.path.join(out_dir, 'frame_000002.vtu'), 'rb') as f:
            sessions[name] = (rows, f.read())
    if 'window' in sessions:
        check(sessions['window'][0] == sessions['headless'][0], 'the window session logs what the headless one does')
        check(sessions['window'][1] == sessions['headless'][1], 'the window T frame is the headless one, byte for byte')

    # T with no --vtk writes its frames, and only those, into sculpt-vtk/
    # (the run is 400 steps, past the default interval of 333 steps);
    # replaying the recorded T writes the same frame.
    with open('rec_headless.txt') as f:
        replay = [line for line in f if ' end' not in line]
    with open('replay.txt', 'w') as f:
        f.write(''.join(replay) + '0.04 end\n')
    shutil.rmtree('sculpt-vtk', ignore_errors=True)
    r = subprocess.run([sculpt, 'run', 'strike.toml', '--script', 'replay.txt', '--headless'],
                       capture_output=True, text=True)
    check(r.returncode == 0, 'T without --vtk: exit %d %s' % (r.returncode, r.stderr))
    check('vtk: 1 frames of the T key written to sculpt-vtk' in r.stdout, 'T without --vtk: summary %s' % r.stdout)
    default_sets = ET.parse(os.path.join('sculpt-vtk', 'run.pvd')).getroot().findall('./Collection/DataSet')
    check([s.get('file') for s in default_sets] == ['frame_000000.vtu'], 'sculpt-vtk/ holds the T frame only')
    check(frame_step(os.path.join('sculpt-vtk', 'frame_000000.vtu')) == [31], 'sculpt-vtk/ frame at step 31')
    with open(os.path.join('sculpt-vtk', 'frame_000000.vtu'), 'rb') as f:
        check(f.read() == sessions['headless'][1], 'the replayed T frame is the recorded one, byte for byte')

    # Bad directories are refused with the path named.
    with open('a_file', 'w') as f:
        f.write('x')
    bad = subprocess.run([sculpt, 'run', 'strike.toml', '--steps', '2', '--vtk', 'a_file'],
                         capture_output=True, text=True)
    check(bad.returncode == 1 and "cannot write the VTK series to 'a_file'" in bad.stderr,
          'a file as --vtk DIR: %d %s' % (bad.returncode, bad.stderr))
    bad = subprocess.run([sculpt, 'run', 'strike.toml', '--steps', '2', '--vtk-every', '5'],
                         capture_output=True, text=True)
    check(bad.returncode == 2, '--vtk-every without --vtk is refused (exit %d)' % bad.returncode)

    print('%d failure(s)' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
