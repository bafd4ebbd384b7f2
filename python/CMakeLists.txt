# The Python module `qcar` (issue 14): a pybind11 extension, qcar._qcar
# (qcar_module.cc), over the C++ libraries, and the package around it
# (qcar/__init__.py). Built into build/python/qcar, so that
# `PYTHONPATH=build/python python3 -c "import qcar"` works after the build;
# installed into PREFIX/lib/python3/dist-packages/qcar (Debian's layout: for
# PREFIX=/usr/local that directory is on Debian's python3 path already).
#
# Debian's python3 (/usr/bin/python3, with python3-numpy) is the interpreter
# built for, not whatever python3 comes first on PATH: the module is an
# extension of one interpreter's ABI. -DPython_EXECUTABLE=... overrides.
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 2.6 CONFIG REQUIRED)
# The interpreter the module is built for, for tests/python (FindPython's
# result variable is local to this directory).
set(QCAR_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "the interpreter the module is built for")

pybind11_add_module(qcar_python NO_EXTRAS qcar_module.cc)
qcar_target_defaults(qcar_python)
target_link_libraries(qcar_python PRIVATE qcar_fit qcar_sim qcar_model)
set_target_properties(qcar_python PROPERTIES OUTPUT_NAME _qcar
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/qcar)

# The package's Python files, linked (not copied) into the build tree so an
# edit shows at once.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/python/qcar)
file(GLOB QCAR_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/qcar/*.py)
foreach(file IN LISTS QCAR_PYTHON_FILES)
  get_filename_component(name ${file} NAME)
  file(CREATE_LINK ${file} ${CMAKE_BINARY_DIR}/python/qcar/${name} SYMBOLIC)
endforeach()

set(QCAR_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "where `cmake --install` puts the qcar package, relative to the prefix")
install(TARGETS qcar_python LIBRARY DESTINATION ${QCAR_PYTHON_INSTALL_DIR}/qcar)
install(FILES ${QCAR_PYTHON_FILES} DESTINATION ${QCAR_PYTHON_INSTALL_DIR}/qcar)
