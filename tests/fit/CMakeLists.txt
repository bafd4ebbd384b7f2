# Tests for fit/.
qcar_add_test(test_fit SOURCES test_nist.cc test_polyfit.cc test_bands.cc test_robust.cc LIBS qcar_fit)

# Speed of the fit (not run by ctest): build/tests/fit/bench_fit
find_package(benchmark REQUIRED)
add_executable(bench_fit bench_fit.cc)
qcar_target_defaults(bench_fit)
target_link_libraries(bench_fit PRIVATE qcar_fit benchmark::benchmark)

# Identification (issue 5): effects, joint fit, the loop on synthetic records.
qcar_add_test(test_identify SOURCES test_identify.cc LIBS qcar_fit)
qcar_add_test(test_identify_parts SOURCES test_identify_parts.cc test_lowpass.cc LIBS qcar_fit Ceres::ceres)
# Identification you can trust (issue 12): protocol, uncertainty, parsimony, bandwidth.
qcar_add_test(test_identify_trust SOURCES test_identify_trust.cc LIBS qcar_fit)
