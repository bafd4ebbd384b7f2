add_library(qcar_fit
  polyfit.cc
  select.cc
  bands.cc
  robust.cc
)
qcar_target_defaults(qcar_fit)
target_link_libraries(qcar_fit PUBLIC qcar_model Eigen3::Eigen PRIVATE qd::qd Boost::headers Threads::Threads)

# --- Identification: effects, joint fit, the loop, the synthetic generator (issue 5) ---
target_sources(qcar_fit PRIVATE differentiate.cc record.cc effect_model.cc joint_fit.cc
               diagnostics.cc identify.cc record_io.cc synthetic.cc lowpass.cc uncertainty.cc plausibility.cc bandwidth.cc)
target_link_libraries(qcar_fit PRIVATE Ceres::ceres NLopt::nlopt)
