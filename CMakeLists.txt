cmake_minimum_required(VERSION 3.25)
project(sculpt VERSION 0.1.0 LANGUAGES CXX)

# One static library per module, linked in the direction the dependency
# arrows of docs/architecture.md point, so the linker (not a convention)
# keeps the layering: a module can only call what it links, and only io
# links toml++ and assimp, only skin links OpenVDB, only png links libpng, only render links OSMesa,
# only the session library links SDL2, only app links CLI11.
#
#   sculpt::parallel <- sculpt::vicinity <- sculpt::core <- sculpt::mesh <- sculpt::io <- sculpt::png (its output files)
#   sculpt::mesh <- sculpt::skin;  sculpt::png, sculpt::skin <- sculpt::render;  io, png, render <- sculpt::session <- sculpt::app <- sculpt

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SCULPT_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
set(SCULPT_SANITIZE "" CACHE STRING
    "Comma-separated sanitizers for every target, e.g. address,undefined (empty: none)")

# Determinism: no fused multiply-add contraction, so a sum rounds the same
# whatever the compiler schedules (docs/architecture.md).
add_compile_options(-Wall -Wextra -Wpedantic -ffp-contract=off)
if(SCULPT_WARNINGS_AS_ERRORS)
  add_compile_options(-Werror)
endif()
if(SCULPT_SANITIZE)
  # A sanitizer report is a failure: stop at the first one, with a stack.
  add_compile_options(-fsanitize=${SCULPT_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${SCULPT_SANITIZE})
endif()
option(SCULPT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; use with SCULPT_SANITIZE=address,undefined)" OFF)
if(SCULPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SCULPT_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # libFuzzer's coverage only in the libraries of what is fuzzed (the loaders
  # of io and the mesh checks it calls; sculpt_fuzz_coverage below), so the
  # tests of the same build run the physics uninstrumented. Nothing else
  # changes: a fuzz build can run the whole test suite (.ci/run's sanitize
  # stage does), and the fuzz targets link libFuzzer.
endif()
function(sculpt_fuzz_coverage target)
  if(SCULPT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link)
  endif()
endfunction()

include(GNUInstallDirs)
find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(tomlplusplus 3 CONFIG REQUIRED)
find_package(CLI11 2 CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(PNG REQUIRED)
find_path(STB_INCLUDE_DIR stb_easy_font.h PATH_SUFFIXES stb REQUIRED)
find_package(SDL2 CONFIG REQUIRED)

# sculpt_module(NAME SOURCES...): the static library sculpt_NAME with the
# alias sculpt::NAME; the public headers are include/sculpt/.
function(sculpt_module name)
  add_library(sculpt_${name} STATIC ${ARGN})
  add_library(sculpt::${name} ALIAS sculpt_${name})
  target_include_directories(sculpt_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
endfunction()

# parallel: the worker pool; the writer thread of frame files.
sculpt_module(parallel src/parallel/worker_pool.cpp src/parallel/writer_thread.cpp)
target_link_libraries(sculpt_parallel PUBLIC Threads::Threads)

# vicinity: the sphere tree and the pair search (over the worker pool).
sculpt_module(vicinity src/vicinity/sphere_tree.cpp src/vicinity/pair_search.cpp)
target_link_libraries(sculpt_vicinity PUBLIC sculpt::parallel Eigen3::Eigen)

# core: the world, lattices, the step, manipulators.
sculpt_module(core
  src/core/world.cpp
  src/core/lattice.cpp
  src/core/stepper.cpp
  src/core/substep_bound.cpp
  src/core/block_cg.cpp
  src/core/coarse_space.cpp
  src/core/block_cholesky.cpp
  src/core/manipulator.cpp
  src/core/solids.cpp
)
target_link_libraries(sculpt_core PUBLIC sculpt::vicinity Eigen3::Eigen Threads::Threads)
target_compile_definitions(sculpt_core PUBLIC SCULPT_VERSION="${PROJECT_VERSION}")

# mesh: triangle meshes as material (the winding-number fill over the worker
# pool) and the surface bound to the objects; between core and the file
# formats of io.
sculpt_module(mesh
  src/mesh/mesh.cpp
  src/mesh/mesh_fill.cpp
  src/mesh/surface_binding.cpp
)
target_link_libraries(sculpt_mesh PUBLIC sculpt::core)
sculpt_fuzz_coverage(sculpt_mesh)

# io: scene, sphere, mesh, state and key-script files; the only module that
# sees toml++ and assimp. The embedded default scene is
# assets/scenes/default.toml compiled in.
set(SCULPT_DEFAULT_SCENE ${CMAKE_CURRENT_SOURCE_DIR}/assets/scenes/default.toml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SCULPT_DEFAULT_SCENE})
file(READ ${SCULPT_DEFAULT_SCENE} SCULPT_DEFAULT_SCENE_TEXT)
configure_file(src/io/default_scene.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_scene.cpp @ONLY)
sculpt_module(io
  src/io/scene_loader.cpp
  src/io/checked_toml.cpp
  src/io/sphere_file.cpp
  src/io/text_file.cpp
  src/io/data_path.cpp
  src/io/output_file.cpp
  src/io/world_check.cpp
  src/io/mesh_import.cpp
  src/io/mesh_export.cpp
  src/io/state_file.cpp
  src/io/key_script.cpp
  src/io/run_fields.cpp
  src/io/run_log.cpp
  src/io/vtk_series.cpp
  src/io/lammps_export.cpp
  src/io/lammps_import.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_scene.cpp
)
target_link_libraries(sculpt_io PUBLIC sculpt::mesh PRIVATE tomlplusplus::tomlplusplus assimp::assimp)
sculpt_fuzz_coverage(sculpt_io)
# Where an installed binary finds its scenes and demos, relative to its own
# folder (bin/ -> share/sculpt/): see src/io/data_path.cpp.
file(RELATIVE_PATH SCULPT_BIN_TO_DATA ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/sculpt)
set_source_files_properties(src/io/data_path.cpp PROPERTIES
  COMPILE_DEFINITIONS SCULPT_BIN_TO_DATA="${SCULPT_BIN_TO_DATA}")

# skin: the material's smooth surface (src/skin/skin.cpp, the only code that
# sees OpenVDB). Debian's libopenvdb-dev ships FindOpenVDB.cmake (no
# OpenVDBConfig.cmake) in lib/<arch>/cmake/OpenVDB; it needs Boost.Iostreams
# (libboost-iostreams-dev) and TBB.
find_path(SCULPT_OPENVDB_MODULE_DIR FindOpenVDB.cmake
          PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB /usr/local/lib/cmake/OpenVDB /usr/lib/cmake/OpenVDB
          REQUIRED)
list(APPEND CMAKE_MODULE_PATH ${SCULPT_OPENVDB_MODULE_DIR})
find_package(OpenVDB REQUIRED)
sculpt_module(skin src/skin/skin.cpp)
target_link_libraries(sculpt_skin PUBLIC sculpt::mesh PRIVATE OpenVDB::openvdb)  # mesh: TriangleMesh
if(SCULPT_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  # oneTBB's headers, which OpenVDB includes, are not instrumented (tests/sanitizer_ignore.txt says why).
  target_compile_options(sculpt_skin PRIVATE -fsanitize-ignorelist=${PROJECT_SOURCE_DIR}/tests/sanitizer_ignore.txt)
endif()

# png: PNG images (libpng); used by the renderer's frames and by sessions.
sculpt_module(png src/io/png_file.cpp)
target_link_libraries(sculpt_png PUBLIC sculpt::core PRIVATE sculpt::io PNG::PNG)  # io: output_file

# render: the only code that sees GL (OSMesa, linked alone: never -lGL,
# which would take the gl* symbols and leave the frames empty).
sculpt_module(render
  src/render/camera.cpp
  src/render/draw_scene.cpp
  src/render/renderer.cpp
  src/render/gl_helpers.cpp
  src/render/frame_recorder.cpp
  src/render/draw_surface.cpp
)
target_include_directories(sculpt_render SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(sculpt_render PUBLIC sculpt::mesh sculpt::skin sculpt::png PRIVATE PkgConfig::OSMESA)

# session: the keyboard, the pacing, the simulation thread and the SDL
# window (window.cpp is the only file that sees SDL).
sculpt_module(session
  src/app/session_core.cpp
  src/app/session_clock.cpp
  src/app/session_view.cpp
  src/app/session.cpp
  src/app/session_outputs.cpp
  src/app/session_window.cpp
  src/app/session_trace.cpp
  src/app/window.cpp
)
target_include_directories(sculpt_session PUBLIC src/app)
target_link_libraries(sculpt_session PUBLIC sculpt::render sculpt::io sculpt::png PRIVATE SDL2::SDL2)

# app: the command line (CLI11) and `sculpt bench` (with its suite of
# scattered bars); the executable is its main().
sculpt_module(app
  src/app/cli.cpp
  src/app/bench_suite.cpp
  src/app/bench_cli.cpp
  src/app/bench_run.cpp
  src/app/bench_files.cpp
  src/app/bench_report.cpp
  src/app/mesh_cli.cpp
  src/app/session_cli.cpp
  src/app/analysis_cli.cpp
  src/app/progress.cpp
)
target_include_directories(sculpt_app PUBLIC src/app)
target_link_libraries(sculpt_app PUBLIC sculpt::session sculpt::render sculpt::io sculpt::png CLI11::CLI11)

add_executable(sculpt src/app/main.cpp)
target_link_libraries(sculpt PRIVATE sculpt::app)

# Install: the binary in bin/, the scenes and demos in share/sculpt/ where the
# binary looks for a relative scene path it cannot find from the current
# folder (`sculpt run demos/cut.toml`; src/io/data_path.cpp).
install(TARGETS sculpt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY assets/scenes assets/demos DESTINATION ${CMAKE_INSTALL_DATADIR}/sculpt)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
elseif(SCULPT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
