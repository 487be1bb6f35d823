cmake_minimum_required(VERSION 3.25)
project(sculpt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Determinism: no fused multiply-add contraction, so a sum rounds the same
# whatever the compiler schedules (docs/architecture.md).
add_compile_options(-Wall -Wextra -Wpedantic -ffp-contract=off)

find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(tomlplusplus 3 CONFIG REQUIRED)
find_package(CLI11 2 CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)  # mesh import and export: only src/io/mesh_*.cpp see it

# The embedded default scene: assets/scenes/default.toml compiled into the binary.
set(SCULPT_DEFAULT_SCENE ${CMAKE_CURRENT_SOURCE_DIR}/assets/scenes/default.toml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SCULPT_DEFAULT_SCENE})
file(READ ${SCULPT_DEFAULT_SCENE} SCULPT_DEFAULT_SCENE_TEXT)
configure_file(src/io/default_scene.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/default_scene.cpp @ONLY)

add_library(sculpt_core STATIC
  src/core/world.cpp
  src/core/lattice.cpp
  src/core/stepper.cpp
  src/core/bench_suite.cpp
  src/core/mesh.cpp
  src/core/mesh_fill.cpp
  src/core/surface_binding.cpp
  src/core/manipulator.cpp
  src/vicinity/sphere_tree.cpp
  src/vicinity/pair_search.cpp
  src/parallel/worker_pool.cpp
  src/io/scene_loader.cpp
  src/io/sphere_file.cpp
  src/io/text_file.cpp
  src/io/mesh_import.cpp
  src/io/mesh_export.cpp
  src/io/state_file.cpp
  src/io/key_script.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/default_scene.cpp
)
target_include_directories(sculpt_core PUBLIC include)
target_link_libraries(sculpt_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE tomlplusplus::tomlplusplus assimp::assimp)
target_compile_definitions(sculpt_core PUBLIC SCULPT_VERSION="${PROJECT_VERSION}")

# Rendering: the only code that sees GL (OSMesa, linked alone: never -lGL,
# which would take the gl* symbols and leave the frames empty), and PNG files.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(PNG REQUIRED)
find_path(STB_INCLUDE_DIR stb_easy_font.h PATH_SUFFIXES stb REQUIRED)
add_library(sculpt_render STATIC
  src/render/camera.cpp
  src/render/draw_scene.cpp
  src/render/renderer.cpp
  src/render/frame_recorder.cpp
  src/render/draw_surface.cpp
  src/io/png_file.cpp
)
target_include_directories(sculpt_render SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(sculpt_render PUBLIC sculpt_core PRIVATE PkgConfig::OSMESA PNG::PNG)

# Sessions: the keyboard, the pacing, the simulation thread and the SDL
# window (window.cpp is the only file that sees SDL).
find_package(SDL2 CONFIG REQUIRED)
add_library(sculpt_session STATIC src/app/session.cpp src/app/window.cpp)
target_include_directories(sculpt_session PUBLIC src/app)
target_link_libraries(sculpt_session PUBLIC sculpt_render PRIVATE SDL2::SDL2)

add_executable(sculpt src/app/main.cpp src/app/cli.cpp src/app/bench.cpp src/app/mesh_cli.cpp src/app/session_cli.cpp)
target_link_libraries(sculpt PRIVATE sculpt_core sculpt_render sculpt_session CLI11::CLI11)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
