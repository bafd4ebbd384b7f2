add_executable(qcar
  main.cc
  cmd_fit.cc
  cmd_identify.cc
  cmd_eval.cc
  cmd_paper.cc
  cmd_sim.cc
  cmd_sweep.cc
  cmd_bench.cc
  cmd_identify_system.cc
  cmd_predict.cc
  plotting.cc
)
qcar_target_defaults(qcar)
target_link_libraries(qcar PRIVATE qcar_paper qcar_fit qcar_sim qcar_model CLI11::CLI11)
target_compile_definitions(qcar PRIVATE QCAR_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools")
set_target_properties(qcar PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
