# The system-identification benchmarks (experiments/benchmarks/run.sh).
# bouc_wen_data generates the Bouc-Wen benchmark's training data around a
# `qcar predict` run of the published model.
add_executable(bouc_wen_data bouc_wen_data.cc)
qcar_target_defaults(bouc_wen_data)
target_link_libraries(bouc_wen_data PRIVATE qcar_fit qcar_model Eigen3::Eigen)
