# Tests for sim/ (and the model/ pieces the simulator adds: force laws,
# similarity scaling, vehicle files). The default suite runs in seconds.
qcar_add_test(sim_verification_test SOURCES verification_test.cc LIBS qcar_sim)
qcar_add_test(sim_unit_test SOURCES force_law_test.cc vehicle_test.cc road_test.cc iso2631_test.cc
              LIBS qcar_sim)
qcar_add_test(sim_cli_test SOURCES cli_test.cc schedule_cli_test.cc sense_cli_test.cc LIBS qcar_sim)
add_dependencies(sim_cli_test qcar)  # it runs the qcar binary
# The error estimate against exact solutions, the step across a road's jump,
# the step warnings and the work limits (issue 9).
qcar_add_test(sim_error_estimate_test SOURCES error_estimate_test.cc LIBS qcar_sim)
# Laws with effects (version-2 component models) in the simulator.
qcar_add_test(sim_effects_test SOURCES effects_test.cc joint_law_test.cc LIBS qcar_sim)
# A lagged scheduling input (version-7 component models) in the simulator.
qcar_add_test(sim_schedule_lag_test SOURCES schedule_lag_test.cc LIBS qcar_sim)
# A damper's acceleration term (an inertance; with a lag after it, the Dyke law).
qcar_add_test(sim_inertance_test SOURCES inertance_test.cc LIBS qcar_sim)

# Speed of the per-step path (Google Benchmark; not run by ctest):
#   cmake --build BUILD --target bench_sim && BUILD/tests/sim/bench_sim
find_package(benchmark REQUIRED)
add_executable(bench_sim bench_sim.cc)
qcar_target_defaults(bench_sim)
target_link_libraries(bench_sim PRIVATE qcar_sim benchmark::benchmark)
# The oscillator structure and the input holds (issue 10).
qcar_add_test(sim_oscillator_test SOURCES oscillator_test.cc LIBS qcar_sim)
# Tire damping (the road's slope at every RK stage) in every engine (issue 11).
qcar_add_test(sim_tire_damping_test SOURCES tire_damping_test.cc LIBS qcar_sim)
