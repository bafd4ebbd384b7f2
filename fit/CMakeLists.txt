add_library(qcar_fit
  polyfit.cc
  select.cc
)
qcar_target_defaults(qcar_fit)
target_link_libraries(qcar_fit PUBLIC qcar_model Eigen3::Eigen PRIVATE qd::qd Boost::headers Threads::Threads)
