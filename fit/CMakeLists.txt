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
               diagnostics.cc identify.cc record_io.cc synthetic.cc lowpass.cc)
target_link_libraries(qcar_fit PRIVATE Ceres::ceres NLopt::nlopt)

# --- System identification by simulation error (issue 10): fit/ uses sim/'s RK engine ---
target_sources(qcar_fit PRIVATE covariance.cc system_record.cc oscillator_structure.cc system_fit.cc
               system_identify.cc synthetic_system.cc system_record_io.cc system_model_io.cc)
target_link_libraries(qcar_fit PUBLIC qcar_sim)
