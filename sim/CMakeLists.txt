# The quarter-car simulator (issue 3). Depends on model/ only, never on fit/.
add_library(qcar_sim
  equilibrium.cc
  iso2631.cc
  road.cc
  simulator.cc
)
qcar_target_defaults(qcar_sim)
target_link_libraries(qcar_sim PUBLIC qcar_model)
