add_library(qcar_fit
  component_fit.cc
  polyfit.cc
  orthogonal.cc
  residual_kernel.cc
  orthogonal_kernel.cc
  select.cc
  bands.cc
  robust.cc
)
qcar_target_defaults(qcar_fit)
target_link_libraries(qcar_fit PUBLIC qcar_model Eigen3::Eigen PRIVATE qd::qd Boost::headers Threads::Threads)

# The refinement's double-double residual pass and the all-degrees fit's two
# passes gain from 512-bit vectors like the batched engine (sim/CMakeLists.txt
# says why the top level leaves AVX-512 out with GCC 12); neither
# fit/residual_kernel.cc nor fit/orthogonal_kernel.cc includes Eigen.
qcar_source_with_avx512(residual_kernel.cc)
qcar_source_with_avx512(orthogonal_kernel.cc)

# --- Identification: effects, joint fit, the loop, the synthetic generator (issue 5) ---
target_sources(qcar_fit PRIVATE differentiate.cc record.cc effect_model.cc joint_fit.cc
               diagnostics.cc identify.cc identify_report.cc aux_use.cc record_io.cc synthetic.cc lowpass.cc
               uncertainty.cc plausibility.cc bandwidth.cc confound.cc
               joint_law_fit.cc identify_joint.cc unschedule.cc joint_with_effects.cc)
target_link_libraries(qcar_fit PRIVATE Ceres::ceres NLopt::nlopt)

# --- System identification by simulation error (issue 10): fit/ uses sim/'s RK engine ---
target_sources(qcar_fit PRIVATE covariance.cc system_record.cc oscillator_structure.cc system_fit.cc
               system_identify.cc synthetic_system.cc system_record_io.cc system_model_io.cc identify_system_report.cc
               loop_rules.cc rig_record.cc rig_identify.cc)
target_link_libraries(qcar_fit PUBLIC qcar_sim)
