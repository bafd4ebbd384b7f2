# Tests for model/.
qcar_add_test(test_model_io
  SOURCES test_units.cc test_table.cc test_read_file.cc test_atomic_file.cc test_output_file.cc test_strict_json.cc test_error.cc test_suggest.cc
          test_component_model.cc
  LIBS qcar_model)
# MATLAB .mat files (libmatio writes the test files).
qcar_add_test(test_matlab SOURCES test_matlab.cc LIBS qcar_model PkgConfig::MATIO)
# Version 2 of the model file, with effects (issue 5).
qcar_add_test(test_model_effects SOURCES test_component_model_effects.cc LIBS qcar_model)
# Version 4, with a scheduling input (issue 12).
qcar_add_test(test_model_schedule SOURCES test_component_model_schedule.cc LIBS qcar_model)
# Version 6, with a joint law in several regressors (issue 12).
qcar_add_test(test_model_joint SOURCES test_joint_law.cc LIBS qcar_model)
qcar_add_test(test_system_model SOURCES test_system_model.cc LIBS qcar_model)

# Speed of the CSV reader (not run by ctest): build/tests/model/bench_table
find_package(benchmark REQUIRED)
add_executable(bench_table bench_table.cc)
qcar_target_defaults(bench_table)
target_link_libraries(bench_table PRIVATE qcar_model benchmark::benchmark)
