# Fuzz harnesses (issue 9): one per reader of untrusted input, each with a
# seed corpus in corpus/NAME/ (see fuzz_harness.h, and tools/fuzz.sh for
# running them). Every harness is built twice over:
#  - fuzz_replay_NAME, with any compiler: a plain driver (replay_main.cc) that
#    runs each saved input once. Test fuzz_replay_NAME, labels "fuzz" and
#    "unit": part of the default suite, so CI replays the corpus without clang.
#  - fuzz_NAME, only in a clang build with -DQCAR_FUZZ=ON: the libFuzzer
#    binary. Test fuzz_NAME, labels "fuzz" and "long": fuzzes for
#    QCAR_FUZZ_SECONDS from the saved corpus (tools/fuzz.sh run).
# `ctest -L fuzz` in the clang build runs both; the default suite (-LE long)
# runs the replays.
set(QCAR_FUZZ_SECONDS 60 CACHE STRING "Seconds each timed fuzz test runs (ctest -L fuzz, clang build)")
set(QCAR_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(qcar_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(fuzz_replay_${name} fuzz_${name}.cc replay_main.cc)
  qcar_target_defaults(fuzz_replay_${name})
  target_link_libraries(fuzz_replay_${name} PRIVATE ${ARG_LIBS})
  add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay_${name} ${QCAR_FUZZ_CORPUS}/${name})
  set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS "fuzz;unit")
  if(QCAR_FUZZ_ACTIVE)
    add_executable(fuzz_${name} fuzz_${name}.cc)
    qcar_target_defaults(fuzz_${name})
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_test(NAME fuzz_${name}
             COMMAND ${CMAKE_COMMAND} -E env QCAR_FUZZ_BUILD=${CMAKE_BINARY_DIR}
                     bash ${PROJECT_SOURCE_DIR}/tools/fuzz.sh run ${name} ${QCAR_FUZZ_SECONDS})
    math(EXPR timeout "${QCAR_FUZZ_SECONDS} + 120")
    set_tests_properties(fuzz_${name} PROPERTIES LABELS "fuzz;long" TIMEOUT ${timeout})
  endif()
endfunction()

qcar_add_fuzz_target(table LIBS qcar_model)
qcar_add_fuzz_target(record LIBS qcar_fit)
qcar_add_fuzz_target(component_model LIBS qcar_model)
qcar_add_fuzz_target(vehicle LIBS qcar_sim)
qcar_add_fuzz_target(sweep_spec LIBS qcar_sim)
qcar_add_fuzz_target(road LIBS qcar_sim)

# No corpus input may reach exit 3 ("internal error", a bug) through the
# command line: each file is run as the input it stands for.
qcar_add_test(cli_corpus_test SOURCES cli_corpus_test.cc LABELS "fuzz;unit")
target_compile_definitions(cli_corpus_test PRIVATE QCAR_FUZZ_CORPUS="${QCAR_FUZZ_CORPUS}")
add_dependencies(cli_corpus_test qcar)
