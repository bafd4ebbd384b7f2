# The quarter-car rig identification (issue 11): the reader in the default
# suite; the identification of generated records, several seconds of
# processor time each, under the label "long" but for the null record and
# the bump stop (the case the component tests' stroke cannot show), and the
# tire-damping record simulated with and without the truth's term (two
# simulations, no loop).
qcar_add_test(test_rig_record SOURCES test_rig_record.cc LIBS qcar_fit)
qcar_add_test(test_rig_identify SOURCES test_rig_identify.cc LIBS qcar_fit FILTER "RigIdentify.NullRecordGetsNothing:RigIdentify.SpringBumpStopIsNamed:RigIdentify.TireDampingTruthSimulatesAtTheNoise")
gtest_discover_tests(test_rig_identify TEST_FILTER "-RigIdentify.NullRecordGetsNothing:RigIdentify.SpringBumpStopIsNamed:RigIdentify.TireDampingTruthSimulatesAtTheNoise" PROPERTIES LABELS long DISCOVERY_TIMEOUT 60)

# Speed (not run by ctest): build/tests/rig/bench_rig
find_package(benchmark REQUIRED)
add_executable(bench_rig bench_rig.cc)
qcar_target_defaults(bench_rig)
target_link_libraries(bench_rig PRIVATE qcar_fit qcar_tools benchmark::benchmark)

qcar_add_test(test_cli_rig SOURCES test_cli_rig.cc LIBS qcar_model)
add_dependencies(test_cli_rig qcar)
