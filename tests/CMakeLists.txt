# Each test is a plain executable registered with CTest (no framework).
# sculpt_add_test(name) builds tests/<name>.cpp against the core library.
function(sculpt_add_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE sculpt_core)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
endfunction()

sculpt_add_test(sphere_tree_test)
sculpt_add_test(pair_search_test)
sculpt_add_test(scene_test)
target_compile_definitions(scene_test PRIVATE SCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
sculpt_add_test(sphere_file_test)
sculpt_add_test(dynamics_test)

# The command line, run as a user would run it.
sculpt_add_test(cli_test)
target_compile_definitions(cli_test PRIVATE SCULPT_BINARY="$<TARGET_FILE:sculpt>")
add_dependencies(cli_test sculpt)
sculpt_add_test(fracture_test)
sculpt_add_test(determinism_test)
sculpt_add_test(allocation_test)

# `sculpt bench`: the suite, the CSV and gnuplot files, and its command line
# (bench.cpp is compiled in, as the app's code is not in the core library).
sculpt_add_test(bench_test)
target_sources(bench_test PRIVATE ${PROJECT_SOURCE_DIR}/src/app/bench.cpp)
target_include_directories(bench_test PRIVATE ${PROJECT_SOURCE_DIR}/src/app)
target_link_libraries(bench_test PRIVATE CLI11::CLI11)
target_compile_definitions(bench_test PRIVATE SCULPT_BINARY="$<TARGET_FILE:sculpt>")
add_dependencies(bench_test sculpt)

# Rendering (OSMesa) and PNG files, on the pixels; skipped (77) without an OSMesa context.
sculpt_add_test(render_test)
target_link_libraries(render_test PRIVATE sculpt_render)
target_compile_definitions(render_test PRIVATE SCULPT_BINARY="$<TARGET_FILE:sculpt>"
                                               SCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(render_test sculpt)

# Meshes: import (assimp, through sculpt_core), fill, surface, export.
sculpt_add_test(mesh_test)
sculpt_add_test(state_test)
sculpt_add_test(mesh_cli_test)
target_compile_definitions(mesh_cli_test PRIVATE SCULPT_BINARY="$<TARGET_FILE:sculpt>")
add_dependencies(mesh_cli_test sculpt)

# Sessions: manipulators on scripted keys, record and replay, key scripts, the clock.
sculpt_add_test(session_test)
target_link_libraries(session_test PRIVATE sculpt_session)
target_compile_definitions(session_test PRIVATE SCULPT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The window: keys injected into a live SDL session (Xvfb or SDL's offscreen driver); 77 without one.
sculpt_add_test(window_test)
target_link_libraries(window_test PRIVATE sculpt_session)

# Sessions on the command line: scripts, records, bad script lines.
sculpt_add_test(session_cli_test)
target_compile_definitions(session_cli_test PRIVATE SCULPT_BINARY="$<TARGET_FILE:sculpt>")
add_dependencies(session_cli_test sculpt)
