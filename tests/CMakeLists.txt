find_package(GTest REQUIRED)
include(GoogleTest)

# qcar_add_test(NAME SOURCES... LIBS... [LABELS ...] [FILTER gtest-filter])
# Each test binary is registered with ctest test by test; the default suite
# (`ctest -LE long`) excludes tests labelled "long".
function(qcar_add_test name)
  cmake_parse_arguments(ARG "" "FILTER" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  qcar_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    QCAR_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../data"
    QCAR_BINARY="$<TARGET_FILE:qcar>"
    QCAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(labels unit)
  if(ARG_LABELS)
    set(labels ${ARG_LABELS})
  endif()
  if(ARG_FILTER)
    gtest_discover_tests(${name} TEST_FILTER "${ARG_FILTER}" PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

add_subdirectory(model)
add_subdirectory(fit)
add_subdirectory(rig)
add_subdirectory(sim)
add_subdirectory(tools)
add_subdirectory(experiments)
add_subdirectory(sweep)
add_subdirectory(figures)
add_subdirectory(fuzz)
add_subdirectory(python)

# The mutation check (tools/mutation_check.sh, tests/mutations.txt): plants
# each listed bug in the source tree, rebuilds, and expects the named test to
# fail; restores the tree after each. It rebuilds this build directory, so it
# runs alone, and never in the default suite (label "long" as well):
#   ctest --test-dir build -L mutation --output-on-failure
add_test(NAME mutation_check COMMAND bash "${PROJECT_SOURCE_DIR}/tools/mutation_check.sh" "${CMAKE_BINARY_DIR}")
set_tests_properties(mutation_check PROPERTIES LABELS "mutation;long" RUN_SERIAL TRUE TIMEOUT 14400)
