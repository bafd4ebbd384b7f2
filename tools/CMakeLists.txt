# The pieces of the command line that tests use too: running programs
# (process), planned outputs, figures.
add_library(qcar_tools STATIC
  outputs.cc
  plotting.cc
  process.cc
)
qcar_target_defaults(qcar_tools)
target_link_libraries(qcar_tools PUBLIC qcar_model CLI11::CLI11)
target_compile_definitions(qcar_tools PRIVATE QCAR_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools")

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
