# Tests for model/.
qcar_add_test(test_model_io
  SOURCES test_units.cc test_table.cc test_atomic_file.cc test_component_model.cc
  LIBS qcar_model)
