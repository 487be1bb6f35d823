# Fuzz targets, one per loader (libFuzzer's LLVMFuzzerTestOneInput):
# scene, sphere_file, key_script, state, mesh, lammps (import-lammps's result files).
#
# Every test build: fuzz_NAME_replay passes each input of corpus/NAME (the
# seeds) and regressions/NAME (inputs that once crashed) through the target
# once, as the CTest test fuzz_NAME_replay.
# -DSCULPT_FUZZ=ON with clang (and -DSCULPT_SANITIZE=address,undefined):
# fuzz_NAME, the libFuzzer executable; tests/fuzz/run.sh runs each for a
# bounded time (.ci/run).
set(SCULPT_FUZZ_TARGETS scene sphere_file key_script state mesh lammps)
foreach(name ${SCULPT_FUZZ_TARGETS})
  if(SCULPT_FUZZ)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_link_libraries(fuzz_${name} PRIVATE sculpt::io)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endif()
  if(BUILD_TESTING)
    add_executable(fuzz_${name}_replay fuzz_${name}.cpp replay_main.cpp)
    target_link_libraries(fuzz_${name}_replay PRIVATE sculpt::io)
    add_test(NAME fuzz_${name}_replay
             COMMAND fuzz_${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(fuzz_${name}_replay PROPERTIES LABELS unit TIMEOUT 300)
  endif()
endforeach()
