#pragma once
/// @file initial_condition.hpp
/// An initial state of the arm on its start constraint, and the scenario with
/// it written in: the verifier's perturbed trajectories, the falsification's
/// worst case and the tuner's robust-set members all start this way.

#include <vector>

#include "switchtune/io/scenario.hpp"

namespace switchtune {

/// Initial condition of one trajectory.
struct InitialCondition {
  std::vector<double> q_rad, dq_rad_per_s, bhat0;
};

/// The initial condition at a point of the verifier's box: end effector offset
/// `du` [m] along the start segment from the reference start, speed `v` [m/s]
/// along it, Bhat_i(0) = bhat_share_i * MB_i. @returns false if out of reach.
bool initial_condition_in_box(const Scenario& sc, const SystemModel& sys, double du, double v,
                              const std::vector<double>& bhat_share, InitialCondition& out);

/// The scenario with a trajectory's initial condition written in (replayable).
Scenario with_initial(const Scenario& sc, const InitialCondition& ic);

}  // namespace switchtune
