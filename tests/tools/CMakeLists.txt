# End-to-end tests of the qcar command line.
qcar_add_test(test_cli_fit SOURCES test_cli_fit.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_fit qcar)
# `qcar identify` end to end (issue 5).
qcar_add_test(test_cli_identify SOURCES test_cli_identify.cc LIBS qcar_fit qcar_model)
add_dependencies(test_cli_identify qcar)
# `qcar identify --lowpass-hz / --decimate` end to end.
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
