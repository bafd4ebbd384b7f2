find_package(GTest REQUIRED)
include(GoogleTest)

# qcar_add_test(NAME SOURCES... LIBS... [LABELS ...])
# Each test binary is registered with ctest test by test; the default suite
# (`ctest -LE long`) excludes tests labelled "long".
function(qcar_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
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
  gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(model)
add_subdirectory(fit)
add_subdirectory(sim)
add_subdirectory(tools)
add_subdirectory(experiments)
add_subdirectory(sweep)
add_subdirectory(figures)
add_subdirectory(fuzz)
