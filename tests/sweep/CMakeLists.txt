# Tests for the batched engine and `qcar sweep` (issue 6). The default suite
# runs in seconds; the speed targets live in bench_batch and `qcar bench`,
# never in timed tests.
qcar_add_test(sweep_batch_test SOURCES batch_test.cc LIBS qcar_sim)
# Sweep specs: run counts, points on demand, LHS strata, value checks (issue 9).
qcar_add_test(sweep_spec_test SOURCES sweep_spec_test.cc LIBS qcar_sim)

# Speed of the batched engine against the scalar path and Boost.Odeint
# (Google Benchmark; not run by ctest):
#   cmake --build BUILD --target bench_batch && BUILD/tests/sweep/bench_batch
find_package(benchmark REQUIRED)
add_executable(bench_batch bench_batch.cc)
qcar_target_defaults(bench_batch)
target_link_libraries(bench_batch PRIVATE qcar_sim benchmark::benchmark)

# Through the qcar binary (QCAR_BINARY): validation, sampling, shards, merge,
# and a real SIGKILL followed by --resume. About 10 s on 2 cores.
qcar_add_test(sweep_cli_test SOURCES sweep_cli_test.cc LIBS qcar_sim)
add_dependencies(sweep_cli_test qcar)
