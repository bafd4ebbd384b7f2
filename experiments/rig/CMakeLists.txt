# The quarter-car rig example (experiments/rig/run.sh): make_rig_record
# writes synthetic rig records with the tests' independent generator
# (tests/rig/rig_generator.h).
add_executable(make_rig_record make_rig_record.cc)
qcar_target_defaults(make_rig_record)
