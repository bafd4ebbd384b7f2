# The pieces of the command line that tests use too: running programs
# (process), planned outputs, figures.
add_library(qcar_tools STATIC
  outputs.cc
  plotting.cc
  process.cc
  yardstick.cc
  usage.cc
)
qcar_target_defaults(qcar_tools)
target_link_libraries(qcar_tools PUBLIC qcar_model CLI11::CLI11)

add_executable(qcar
  main.cc
  cmd_fit.cc
  cmd_identify.cc
  cmd_eval.cc
  cmd_paper.cc
  cmd_sim.cc
  cmd_sweep.cc
  sweep_checkpoint.cc
  cmd_bench.cc
  cmd_identify_system.cc
  cmd_predict.cc
  input_options.cc
)
qcar_target_defaults(qcar)
target_link_libraries(qcar PRIVATE qcar_tools qcar_paper qcar_fit qcar_sim qcar_model CLI11::CLI11)
set_target_properties(qcar PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# The plot scripts, found relative to the binary (tools/plotting.h): linked
# into build/share/qcar/tools for the build tree (an edit shows at once),
# installed into PREFIX/share/qcar/tools beside PREFIX/bin/qcar.
file(GLOB QCAR_PLOT_SCRIPTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.py)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/qcar/tools)
foreach(script IN LISTS QCAR_PLOT_SCRIPTS)
  get_filename_component(name ${script} NAME)
  file(CREATE_LINK ${script} ${CMAKE_BINARY_DIR}/share/qcar/tools/${name} SYMBOLIC)
endforeach()
install(TARGETS qcar RUNTIME DESTINATION bin)
install(FILES ${QCAR_PLOT_SCRIPTS} DESTINATION share/qcar/tools)
