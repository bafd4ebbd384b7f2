# Tests for fit/.
qcar_add_test(test_fit SOURCES test_nist.cc test_polyfit.cc test_bands.cc test_robust.cc test_orthogonal.cc LIBS qcar_fit)

# Speed of the fit (not run by ctest): build/tests/fit/bench_fit
find_package(benchmark REQUIRED)
add_executable(bench_fit bench_fit.cc)
qcar_target_defaults(bench_fit)
target_link_libraries(bench_fit PRIVATE qcar_fit benchmark::benchmark)
# BM_ScheduledBoucWenSweep runs the sweep's templates compiled here: with
# fit/joint_fit.cc's inlining budget (fit/CMakeLists.txt), so that it
# measures the code `qcar identify` runs (the Jets' Eigen loops inlined).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(bench_fit.cc PROPERTIES COMPILE_OPTIONS "--param=inline-unit-growth=80")
endif()

# Identification (issue 5): effects, joint fit, the loop on synthetic records.
qcar_add_test(test_identify SOURCES test_identify.cc LIBS qcar_fit)
# Identification against truths written in the test (issue 16): parameters
# inside their intervals, coverage, the ΔBIC threshold, power, AR(1) noise,
# mis-specified truths. IdentifyGap.* would be known gaps (none open), run
# outside the default suite (label long): ctest -R ^IdentifyGap
qcar_add_test(test_identify_oracle SOURCES test_identify_oracle.cc LIBS qcar_fit FILTER "-IdentifyGap.*")
gtest_discover_tests(test_identify_oracle TEST_FILTER "IdentifyGap.*"
                     PROPERTIES LABELS long DISCOVERY_TIMEOUT 60)
qcar_add_test(test_identify_parts SOURCES test_identify_parts.cc test_lowpass.cc LIBS qcar_fit Ceres::ceres)
# Identification you can trust (issue 12): protocol, uncertainty, parsimony, bandwidth.
qcar_add_test(test_identify_trust SOURCES test_identify_trust.cc LIBS qcar_fit)
# Scheduled effects (issue 12, several inputs): parameters affine in a voltage.
qcar_add_test(test_identify_schedule SOURCES test_identify_schedule.cc LIBS qcar_fit)
qcar_add_test(test_identify_schedule_lag SOURCES test_identify_schedule_lag.cc LIBS qcar_fit)
qcar_add_test(test_identify_schedule_bouc_wen SOURCES test_identify_schedule_bouc_wen.cc LIBS qcar_fit)
# A Bouc-Wen state's integration over a record against a dopri5 oracle (issue 15).
qcar_add_test(test_effect_integration SOURCES test_effect_integration.cc LIBS qcar_fit)
# The one-sweep Jacobian, the streamed uncertainty, threads (issue 15).
qcar_add_test(test_identify_sweep SOURCES test_identify_sweep.cc LIBS qcar_fit)
# A joint law in several regressors (issue 12, several inputs).
qcar_add_test(test_joint_law_fit SOURCES test_joint_law_fit.cc LIBS qcar_fit)
qcar_add_test(test_system_fit SOURCES test_system_fit.cc LIBS qcar_fit)
qcar_add_test(test_bounded_solver SOURCES test_bounded_solver.cc test_jet_cost.cc LIBS Ceres::ceres)

# Speed of the system identification (not run by ctest): build/tests/fit/bench_system
add_executable(bench_system bench_system.cc)
qcar_target_defaults(bench_system)
target_link_libraries(bench_system PRIVATE qcar_fit benchmark::benchmark)
target_compile_definitions(bench_system PRIVATE QCAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The Bouc-Wen record takes minutes (five candidate effects, each with three
# shape starts, on a strongly hysteretic record): label long.
qcar_add_test(test_system_identify SOURCES test_system_identify.cc LIBS qcar_fit FILTER "-*BoucWen*")
gtest_discover_tests(test_system_identify TEST_FILTER "*BoucWen*" PROPERTIES LABELS long DISCOVERY_TIMEOUT 60)
qcar_add_test(test_identify_unschedule SOURCES test_identify_unschedule.cc LIBS qcar_fit)
qcar_add_test(test_joint_with_effects SOURCES test_joint_with_effects.cc LIBS qcar_fit)
# Intervals of the joint law with the loop's effects (issue 12, item 2):
# the 200-seed coverage is label long (ctest -R JointLawWithEffectsCoverageLong).
qcar_add_test(test_joint_with_effects_intervals SOURCES test_joint_with_effects_intervals.cc LIBS qcar_fit
              FILTER "-*CoverageLong.*")
gtest_discover_tests(test_joint_with_effects_intervals TEST_FILTER "*CoverageLong.*"
                     PROPERTIES LABELS long DISCOVERY_TIMEOUT 60)
qcar_add_test(test_plausibility SOURCES test_plausibility.cc LIBS qcar_fit)
