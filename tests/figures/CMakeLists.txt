# The figure test (tests/figures/test_figures.py, Python's unittest): every
# figure kind qcar draws, rendered by the real commands from small generated
# inputs and checked through matplotlib. Debian's python3, as the tools use.
if(EXISTS /usr/bin/python3)
  set(QCAR_FIGURE_PYTHON /usr/bin/python3)
else()
  find_program(QCAR_FIGURE_PYTHON python3 REQUIRED)
endif()
foreach(group AuditCatchesDefects FitFigure IdentifyFigure SimFigure CompareFigure PaperFigures SweepFigures
              PythonTourFigures)
  add_test(NAME figures.${group}
           COMMAND ${QCAR_FIGURE_PYTHON} -m unittest -v test_figures.${group}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(figures.${group} PROPERTIES
    LABELS figures
    TIMEOUT 600
    ENVIRONMENT "QCAR=$<TARGET_FILE:qcar>;QCAR_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_BINARY_DIR}/python")
endforeach()
