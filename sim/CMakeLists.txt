# The quarter-car simulator (issue 3). Depends on model/ only.
add_library(qcar_sim INTERFACE)
target_link_libraries(qcar_sim INTERFACE qcar_model)
