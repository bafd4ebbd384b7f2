# The quarter-car simulator (issue 3). Depends on model/ only, never on fit/.
add_library(qcar_sim
  batch.cc
  equilibrium.cc
  iso2631.cc
  metrics.cc
  road.cc
  report.cc
  sampled_input.cc
  simulator.cc
  sweep_file.cc
  sweep_run.cc
  sweep.cc
)
qcar_target_defaults(qcar_sim)
target_link_libraries(qcar_sim PUBLIC qcar_model Threads::Threads PRIVATE Boost::headers)

# The batched engine's kernel (sim/batch.cc) is a translation unit that
# benefits from 512-bit vectors (1.5x here: 113 vs 77 M RK4 steps/s on one
# core, bench_batch). The top-level build leaves AVX-512 out with GCC 12
# because of false warnings in Eigen's AVX-512 code; batch.cc includes no Eigen,
# so it gets AVX-512 back when -march=native has it on this CPU.
qcar_source_with_avx512(batch.cc)
