# The quarter-car simulator (issue 3). Depends on model/ only, never on fit/.
add_library(qcar_sim
  batch.cc
  equilibrium.cc
  iso2631.cc
  metrics.cc
  road.cc
  sampled_input.cc
  simulator.cc
  sweep.cc
)
qcar_target_defaults(qcar_sim)
target_link_libraries(qcar_sim PUBLIC qcar_model Threads::Threads PRIVATE Boost::headers)

# The batched engine's kernel (sim/batch.cc) is the one translation unit that
# benefits from 512-bit vectors (1.5x here: 113 vs 77 M RK4 steps/s on one
# core, bench_batch). The top-level build leaves AVX-512 out with GCC 12
# because of false warnings in Eigen's AVX-512 code; batch.cc includes no Eigen,
# so it gets AVX-512 back when -march=native has it on this CPU.
if(QCAR_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  execute_process(COMMAND ${CMAKE_CXX_COMPILER} -march=native -Q --help=target
                  OUTPUT_VARIABLE QCAR_NATIVE_TARGET ERROR_QUIET)
  if(QCAR_NATIVE_TARGET MATCHES "-mavx512f[ \t]+\\[enabled\\]" AND QCAR_NATIVE_TARGET MATCHES "-mavx512vl[ \t]+\\[enabled\\]"
     AND QCAR_NATIVE_TARGET MATCHES "-mavx512dq[ \t]+\\[enabled\\]")
    set_source_files_properties(batch.cc PROPERTIES COMPILE_OPTIONS
                                "-mavx512f;-mavx512vl;-mavx512dq;-mprefer-vector-width=512")
    message(STATUS "qcar: sim/batch.cc built with AVX-512")
  endif()
endif()
