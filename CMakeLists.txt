cmake_minimum_required(VERSION 3.25)
project(qcar VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the simulator's speed targets and the fit's timing are
# stated for optimized builds.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The libraries are linked into the qcar binary and into the Python module (a
# shared object), so they are position independent. -fno-semantic-interposition
# keeps GCC inlining calls within a library as it does without -fPIC.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-fno-semantic-interposition)
endif()

# qcar is built from source on the machine that runs it, so by default it uses
# that machine's instruction set (FMA for double-double arithmetic in the fit,
# SIMD width for the batched simulator). Turn off for portable binaries.
option(QCAR_NATIVE "Optimize for the building machine (-march=native)" ON)
if(QCAR_NATIVE)
  add_compile_options(-march=native)
  # GCC 12 reports false "uninitialized" warnings inside Eigen's AVX-512
  # kernels; AVX2 + FMA is kept, AVX-512 is left out with that compiler.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-mno-avx512f)
  endif()
endif()
option(QCAR_WERROR "Treat warnings in qcar's own code as errors" OFF)
set(QCAR_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(QCAR_WERROR)
  list(APPEND QCAR_WARNINGS -Werror)
endif()

# Fuzzing (tests/fuzz/, driven by tools/fuzz.sh in a build directory of its
# own): with clang and libFuzzer, every target is compiled with coverage
# instrumentation and ASan+UBSan, and each harness links libFuzzer. Any other
# compiler, or QCAR_FUZZ off, builds only the plain replay drivers, which the
# default suite runs over the saved corpus.
option(QCAR_FUZZ "Build the libFuzzer harnesses (clang with libclang_rt.fuzzer; see tools/fuzz.sh)" OFF)
set(QCAR_FUZZ_ACTIVE OFF)
if(QCAR_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(STATUS "qcar: fuzz harnesses skipped: QCAR_FUZZ needs clang, this is ${CMAKE_CXX_COMPILER_ID} "
                 "(tools/fuzz.sh configures a clang build); the corpus replay is built")
elseif(QCAR_FUZZ)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_LINK_OPTIONS -fsanitize=fuzzer)
  check_cxx_source_compiles("#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }"
                            QCAR_HAVE_LIBFUZZER)
  unset(CMAKE_REQUIRED_LINK_OPTIONS)
  if(QCAR_HAVE_LIBFUZZER)
    set(QCAR_FUZZ_ACTIVE ON)
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                        -fno-omit-frame-pointer -g)
    add_link_options(-fsanitize=address,undefined)
    message(STATUS "qcar: fuzz harnesses built with libFuzzer, ASan and UBSan")
  else()
    message(STATUS "qcar: fuzz harnesses skipped: ${CMAKE_CXX_COMPILER} cannot link -fsanitize=fuzzer "
                   "(Debian: apt-get install libclang-rt-dev); the corpus replay is built")
  endif()
else()
  message(STATUS "qcar: fuzz harnesses not built (QCAR_FUZZ=OFF; tools/fuzz.sh builds them with clang); "
                 "the corpus replay is part of the default suite")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED)
# libmatio (MATLAB .mat files, v4, v5 and v7.3 through HDF5) ships a
# pkg-config file, no CMake config, in Debian.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

# QD (double-double arithmetic) ships no CMake config in Debian.
find_path(QD_INCLUDE_DIR qd/dd_real.h REQUIRED)
find_library(QD_LIBRARY qd REQUIRED)
add_library(qd::qd UNKNOWN IMPORTED)
set_target_properties(qd::qd PROPERTIES IMPORTED_LOCATION "${QD_LIBRARY}"
                      INTERFACE_INCLUDE_DIRECTORIES "${QD_INCLUDE_DIR}")

configure_file(model/version.h.in ${CMAKE_BINARY_DIR}/generated/model/version.h @ONLY)

# Every target includes headers as "model/x.h", "fit/x.h", "sim/x.h".
function(qcar_target_defaults target)
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
  target_compile_options(${target} PRIVATE ${QCAR_WARNINGS})
endfunction()

# AVX-512 back for one source file that includes no Eigen (the batched
# engine, the fit's double-double residual pass), when -march=native has it
# on this CPU and the compiler is the GCC 12 that had it left out above.
# Called from the directory that owns the file.
function(qcar_source_with_avx512 file)
  if(QCAR_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -march=native -Q --help=target
                    OUTPUT_VARIABLE native_target ERROR_QUIET)
    if(native_target MATCHES "-mavx512f[ \t]+\\[enabled\\]" AND native_target MATCHES "-mavx512vl[ \t]+\\[enabled\\]"
       AND native_target MATCHES "-mavx512dq[ \t]+\\[enabled\\]")
      set_source_files_properties(${file} PROPERTIES COMPILE_OPTIONS
                                  "-mavx512f;-mavx512vl;-mavx512dq;-mprefer-vector-width=512")
      message(STATUS "qcar: ${file} built with AVX-512")
    endif()
  endif()
endfunction()

add_subdirectory(model)
add_subdirectory(fit)
add_subdirectory(sim)
add_subdirectory(experiments)
add_subdirectory(tools)
add_subdirectory(python)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
