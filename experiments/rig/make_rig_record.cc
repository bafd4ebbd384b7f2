// Writes a synthetic quarter-car rig record and the vehicle file of its
// component laws (tests/rig/rig_generator.h, the tests' generator):
//   make_rig_record OUT.csv VEHICLE.json [--effect NAME] [--duration S]
//                   [--rate HZ] [--seed N] [--amplitude M] [--noise-scale K]
// NAME: none (default), spring_bump_stop, spring_friction, spring_hysteresis,
// damper_friction, damper_lag, damper_hysteresis, tire_damping, top_mount (out
// of the library).

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

#include "tests/rig/rig_csv.h"
#include "tests/rig/rig_generator.h"

using qcar::testing::RigTruth;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: make_rig_record OUT.csv VEHICLE.json [--effect NAME] [--duration S] [--rate HZ] [--seed N] "
                 "[--amplitude M] [--noise-scale K]\n";
    return 1;
  }
  RigTruth truth;
  qcar::testing::RigRun run;
  qcar::testing::RigNoise noise;
  std::string effect = "none";
  double noise_scale = 1;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--effect") effect = value;
    else if (flag == "--duration") run.duration = std::atof(value.c_str());
    else if (flag == "--rate") run.sample_rate = std::atof(value.c_str());
    else if (flag == "--seed") run.seed = static_cast<unsigned>(std::atoi(value.c_str()));
    else if (flag == "--amplitude") run.amplitude = std::atof(value.c_str());
    else if (flag == "--noise-scale") noise_scale = std::atof(value.c_str());
    else {
      std::cerr << "make_rig_record: unknown option " << flag << "\n";
      return 1;
    }
  }
  if (!(run.duration > 0 && run.sample_rate > 0 && noise_scale >= 0)) {
    std::cerr << "make_rig_record: duration, rate must be > 0 and noise scale >= 0\n";
    return 1;
  }
  for (double* v : {&noise.road, &noise.a_s, &noise.a_u, &noise.x_s, &noise.x_u, &noise.susp_travel, &noise.tire_force}) {
    *v *= noise_scale;
  }
  if (!qcar::testing::RigTruthFor(effect, &truth)) {
    std::cerr << "make_rig_record: unknown effect " << effect << "\n";
    return 1;
  }
  const auto record = qcar::testing::GenerateRig(truth, run, noise);
  std::ofstream(argv[1]) << qcar::testing::RigCsv(record);
  std::ofstream(argv[2]) << qcar::testing::RigVehicleJson(truth);
  std::cerr << "make_rig_record: " << record.t.size() << " rows, " << record.lift_off_samples
            << " samples with the wheel off the post\n";
  return 0;
}
