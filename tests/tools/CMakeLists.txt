# End-to-end tests of the qcar command line.
qcar_add_test(test_cli_fit SOURCES test_cli_fit.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_fit qcar)
# `qcar identify` end to end (issue 5).
qcar_add_test(test_cli_identify SOURCES test_cli_identify.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify qcar)
# `qcar identify --lowpass-hz / --decimate` end to end.
# `qcar identify --joint` (issue 12, a joint law in several regressors).
qcar_add_test(test_cli_identify_joint SOURCES test_cli_identify_joint.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify_joint qcar)
# `qcar identify --model-out`: the polynomial's stderr/ci95 in the file's units, `model_written`.
qcar_add_test(test_cli_identify_model_intervals SOURCES test_cli_identify_model_intervals.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify_model_intervals qcar)
# `qcar identify --model-out` with a lagged scheduling input (version 7) and `qcar sim` on it.
qcar_add_test(test_cli_identify_schedule_lag SOURCES test_cli_identify_schedule_lag.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify_schedule_lag qcar)
qcar_add_test(test_cli_identify_filter SOURCES test_cli_identify_filter.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify_filter qcar)
# `qcar identify-system` and `qcar predict` end to end (issue 10).
qcar_add_test(test_cli_identify_system SOURCES test_cli_identify_system.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify_system qcar)
# Running programs without a shell (tools/process.h).
qcar_add_test(test_process SOURCES test_process.cc LIBS qcar_tools)
# Hardening end to end: no shell, strict JSON, exit codes, protected outputs.
qcar_add_test(test_cli_hardening SOURCES test_cli_hardening.cc LIBS qcar_model)
add_dependencies(test_cli_hardening qcar)
# Reading inputs: CSV dialects, their options, caps and non-regular files.
qcar_add_test(test_cli_input SOURCES test_cli_input.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_input qcar)
# `qcar fit` bands and robust fits, `qcar eval --interval`.
qcar_add_test(test_cli_fit_bands SOURCES test_cli_fit_bands.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_fit_bands qcar)

# Python-side checks of the binary (Debian's python3 with numpy, as the tools use):
# every output CSV reads with numpy.genfromtxt and the csv module; every README
# example runs verbatim.
if(EXISTS /usr/bin/python3)
  set(QCAR_TOOLS_TEST_PYTHON /usr/bin/python3)
else()
  find_program(QCAR_TOOLS_TEST_PYTHON python3 REQUIRED)
endif()
foreach(script test_output_csv test_readme_examples test_cli_units)
  add_test(NAME tools.${script}
           COMMAND ${QCAR_TOOLS_TEST_PYTHON} -m unittest -v ${script}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(tools.${script} PROPERTIES
    LABELS cli
    TIMEOUT 600
    ENVIRONMENT "QCAR=$<TARGET_FILE:qcar>;QCAR_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
