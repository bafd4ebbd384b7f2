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
# fit/joint_fit.cc instantiates the Jacobian sweep on every Jet width, which
# uses up GCC's budget for inlining into one unit (--param inline-unit-growth,
# 40 % by default). The Jets' small Eigen vector operations then stay calls;
# on the Dyke record they were 60 % of a scheduled Bouc-Wen state's RK4
# (README, Speed). At 80 all of them are inlined.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(joint_fit.cc PROPERTIES COMPILE_OPTIONS "--param=inline-unit-growth=80")
endif()

# --- System identification by simulation error (issue 10): fit/ uses sim/'s RK engine ---
target_sources(qcar_fit PRIVATE covariance.cc system_record.cc oscillator_structure.cc system_fit.cc
               system_identify.cc synthetic_system.cc system_record_io.cc system_model_io.cc identify_system_report.cc
               loop_rules.cc rig_record.cc rig_identify.cc)
target_link_libraries(qcar_fit PUBLIC qcar_sim)
# The same for fit/system_fit.cc, which instantiates the simulated segments
# on Jets of every parameter count: at the default its Jets' vector
# operations stayed calls, 47 % of the Silverbox identification (README,
# Speed); at 300 the hot ones are inlined (1000 gained nothing more, nor did
# 300 for joint_fit.cc on the bench's identify records). Not in the sanitizer
# build (tools/sanitize.sh, which CI runs), where it only cost compile time:
# 270 s instead of 157 s for this file.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  set_source_files_properties(system_fit.cc PROPERTIES COMPILE_OPTIONS "--param=inline-unit-growth=300")
endif()
