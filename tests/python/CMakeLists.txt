# The Python module's tests (pytest, Debian's python3-pytest), one ctest test
# per file, in the default suite. They run the module and the qcar binary on
# the same inputs and compare (tests/python/conftest.py).
foreach(group fit sim sweep identify identify_system dask install)
  add_test(NAME python.${group}
           COMMAND ${QCAR_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider test_${group}.py
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python.${group} PROPERTIES
    LABELS python
    TIMEOUT 600
    ENVIRONMENT "QCAR=$<TARGET_FILE:qcar>;MAKE_RIG_RECORD=$<TARGET_FILE:make_rig_record>;QCAR_SOURCE_DIR=${PROJECT_SOURCE_DIR};QCAR_BUILD_DIR=${CMAKE_BINARY_DIR};PYTHONPATH=${CMAKE_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
endforeach()
