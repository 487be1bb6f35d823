# An installed tree works on its own: `cmake --install BUILD_DIR --prefix P`
# puts bin/sculpt, share/sculpt/scenes and share/sculpt/demos in place, and
# the installed binary, run from a folder with no assets in it, runs the
# default scene and finds the installed scenes and demos by their relative
# names. Run with cmake -DBUILD_DIR=... -DWORK_DIR=... -P install_test.cmake.
set(prefix ${WORK_DIR}/prefix)
set(elsewhere ${WORK_DIR}/elsewhere)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${elsewhere})

set(failures 0)
macro(fail message)
  message(SEND_ERROR "install_test: ${message}")
  math(EXPR failures "${failures} + 1")
endmacro()

execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix}
                RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE out)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "install_test: cmake --install failed (${status}):\n${out}")
endif()
foreach(f bin/sculpt share/sculpt/scenes/default.toml share/sculpt/scenes/bench-64-bars.toml
          share/sculpt/demos/cut.toml share/sculpt/demos/cut.keys share/sculpt/demos/bend.keys)
  if(NOT EXISTS ${prefix}/${f})
    fail("${f} was not installed")
  endif()
endforeach()

# run_installed(NAME EXPECT_STATUS ARGS...): runs PREFIX/bin/sculpt ARGS in a
# folder without assets; its output is in ${NAME}_out.
function(run_installed name expect)
  execute_process(COMMAND ${prefix}/bin/sculpt ${ARGN} WORKING_DIRECTORY ${elsewhere}
                  RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE out TIMEOUT 120)
  set(${name}_out "${out}" PARENT_SCOPE)
  if(NOT status STREQUAL "${expect}")
    message(SEND_ERROR "install_test: sculpt ${ARGN}: exit ${status}, expected ${expect}:\n${out}")
    set(failures 1 PARENT_SCOPE)
  endif()
endfunction()

# The default scene (embedded), a short run.
run_installed(default 0 run --duration 0.005)
if(NOT default_out MATCHES "objects")
  fail("sculpt run printed no object count:\n${default_out}")
endif()
# An installed scene and a demo, by the names they are documented under.
run_installed(bars 0 run scenes/bench-64-bars.toml --steps 3)
run_installed(cut 0 run demos/cut.toml --steps 3)
if(NOT cut_out MATCHES "scene: [^\n]*/share/sculpt/demos/cut.toml")
  fail("sculpt run demos/cut.toml did not run the installed demo:\n${cut_out}")
endif()
# A name that is in neither place is refused as a bad command line, naming it.
run_installed(missing 2 run demos/no-such-scene.toml)
if(NOT missing_out MATCHES "demos/no-such-scene.toml" OR NOT missing_out MATCHES "share/sculpt")
  fail("the error for a missing scene does not name it:\n${missing_out}")
endif()

if(failures GREATER 0)
  message(FATAL_ERROR "install_test: failed")
endif()
message(STATUS "install_test: the installed tree runs")
