# Tests for model/.
qcar_add_test(test_model_io
  SOURCES test_units.cc test_table.cc test_atomic_file.cc test_component_model.cc
  LIBS qcar_model)
# Version 2 of the model file, with effects (issue 5).
qcar_add_test(test_model_effects SOURCES test_component_model_effects.cc LIBS qcar_model)
qcar_add_test(test_system_model SOURCES test_system_model.cc LIBS qcar_model)
