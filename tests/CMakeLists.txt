# Each test is a plain executable registered with CTest (no framework).
#
# sculpt_add_test(NAME LABEL label [LIBS lib...] [TIMEOUT seconds] [BINARY] [SERIAL])
# builds tests/NAME.cpp against the given module libraries (sculpt::core when
# none is given), labels it (unit, cli, render, session: `ctest -L unit`), and
# gives it a timeout (default 300 s, 4x that in a sanitizer build; a hung test
# fails instead of stalling CI).
# BINARY: the test runs the sculpt executable (SCULPT_BINARY is its path).
# SERIAL: never run beside another test (it paces against the wall clock).
# Exit status 77 means skipped (no OSMesa context, no display).
function(sculpt_add_test name)
  cmake_parse_arguments(ARG "BINARY;SERIAL" "LABEL;TIMEOUT" "LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    message(FATAL_ERROR "sculpt_add_test(${name}): give a LABEL (unit, cli, render or session)")
  endif()
  if(NOT ARG_LIBS)
    set(ARG_LIBS sculpt::core)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  if(SCULPT_SANITIZE)
    math(EXPR ARG_TIMEOUT "${ARG_TIMEOUT} * 4")  # sanitized code runs several times slower
  endif()
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(ARG_BINARY)
    target_compile_definitions(${name} PRIVATE SCULPT_BINARY="$<TARGET_FILE:sculpt>")
    add_dependencies(${name} sculpt)
  endif()
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77 LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT})
  if(ARG_SERIAL)
    set_tests_properties(${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
endfunction()

# The library modules, called directly.
sculpt_add_test(sphere_tree_test LABEL unit)
sculpt_add_test(pair_search_test LABEL unit)
sculpt_add_test(dynamics_test LABEL unit)
sculpt_add_test(implicit_test LABEL unit)
sculpt_add_test(substep_test LABEL unit)
sculpt_add_test(block_cholesky_test LABEL unit)
sculpt_add_test(fracture_test LABEL unit)
sculpt_add_test(determinism_test LABEL unit)
# The same, briefly, on the default scene: short enough for ThreadSanitizer (.ci/run).
sculpt_add_test(thread_test LABEL unit LIBS sculpt::io)
sculpt_add_test(pinned_hash_test LABEL unit)
sculpt_add_test(allocation_test LABEL unit LIBS sculpt::io)
sculpt_add_test(scene_test LABEL unit LIBS sculpt::io)
sculpt_add_test(sphere_file_test LABEL unit LIBS sculpt::io)
# Meshes: import (assimp, through sculpt::io), fill, surface, export; save and resume.
sculpt_add_test(mesh_test LABEL unit LIBS sculpt::io)
sculpt_add_test(state_test LABEL unit LIBS sculpt::io)
# The names of the enums: the tables, the scene loader and the command line.
sculpt_add_test(names_test LABEL unit LIBS sculpt::io BINARY)
sculpt_add_test(plastic_test LABEL unit LIBS sculpt::io)
# The longest runs under the sanitizers (minutes each) start first, so
# that `ctest -j2` on a fresh build (no timings of its own yet) does not end on
# one of them alone.
set_tests_properties(mesh_test implicit_test plastic_test PROPERTIES COST 1000)

# The command line, run as a user would run it.
sculpt_add_test(cli_test LABEL cli BINARY)
sculpt_add_test(mesh_cli_test LABEL cli LIBS sculpt::io BINARY)
# `sculpt bench`: the suite, the CSV and gnuplot files, and its command line.
sculpt_add_test(bench_test LABEL cli LIBS sculpt::app BINARY)

# Rendering (OSMesa) and PNG files, on the pixels; skipped (77) without an OSMesa context.
sculpt_add_test(render_test LABEL render LIBS sculpt::render sculpt::io BINARY)

# Sessions: manipulators on scripted keys, record and replay, key scripts, the clock.
sculpt_add_test(session_test LABEL session LIBS sculpt::session)
# The window: keys injected into a live SDL session (Xvfb or SDL's offscreen driver); 77 without one.
sculpt_add_test(window_test LABEL session LIBS sculpt::session SERIAL)
# Sessions on the command line: scripts, records, bad script lines.
sculpt_add_test(session_cli_test LABEL session BINARY)

# An installed tree: `cmake --install` into a temporary prefix, then the
# installed binary runs the default scene and finds its installed scenes and
# demos from another folder.
add_test(NAME install_test
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install_test PROPERTIES LABELS cli TIMEOUT 300)

# Output files: devices written not replaced, a full disk reported, no partial files (io/output_file).
sculpt_add_test(output_test LABEL cli LIBS sculpt::io sculpt::png BINARY)
# Input checks: loaders read regular files only, numbers from every source finite and in range.
sculpt_add_test(input_test LABEL cli LIBS sculpt::io BINARY)

# Fuzz targets (tests/fuzz): each loader's seeds and regressions replayed in every build.
add_subdirectory(fuzz)

# The run log (--log) and `sculpt plot`: energies of a two-body oscillator against the closed form.
sculpt_add_test(run_log_test LABEL cli BINARY)

# The ParaView series (--vtk): the .pvd and .vtu files parsed as XML, counts and array lengths;
# export-lammps run in LAMMPS: the cantilever's tip sag, a broken bar's pieces (77 without lmp).
find_program(SCULPT_PYTHON3 python3)
if(SCULPT_PYTHON3)
  add_test(NAME vtk_test COMMAND ${SCULPT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vtk_test.py
                                 $<TARGET_FILE:sculpt> ${CMAKE_CURRENT_BINARY_DIR}/vtk_test_work)
  add_test(NAME lammps_test COMMAND ${SCULPT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/lammps_test.py
                                    $<TARGET_FILE:sculpt> ${CMAKE_CURRENT_BINARY_DIR}/lammps_test_work)
  set_tests_properties(vtk_test PROPERTIES LABELS cli TIMEOUT 300)
  set_tests_properties(lammps_test PROPERTIES LABELS cli TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()

# The skin (OpenVDB): closed, near the spheres, split by the cut demo (played as a script), read back.
sculpt_add_test(skin_test LABEL session LIBS sculpt::skin sculpt::session sculpt::io)
