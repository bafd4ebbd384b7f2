#pragma once
// The road at one instant, as a quarter car whose tire effects need the
// tire's deflection rate takes it at each RK stage: the height and its time
// derivative (sim/road.h says how each road defines the slope). The 4-state
// quarter car takes the height alone.

namespace qcar::sim {

struct RoadPoint {
  double height = 0.0;  // m, upward positive
  double slope = 0.0;   // dr/dt, m/s
};

}  // namespace qcar::sim
