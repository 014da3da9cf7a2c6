#pragma once
/// @file moea.hpp
/// The multi-objective stage of the tuner (SPEC section 7, the Pareto front
/// over the whole space): pagmo2's NSGA-II, MOEA/D or NSPSO in the unit cube
/// of the free parameters, on the two front axes, every population evaluated
/// through the engine (Engine::eval_batch: parallel, cached, budgeted, and
/// independent of the number of threads); and the hypervolume of a front
/// (pagmo::hypervolume) that measures how well the front was found.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "switchtune/tuning/parameter_space.hpp"
#include "switchtune/tuning/pareto.hpp"
#include "switchtune/tuning/tuner.hpp"

namespace switchtune::tuning {

/// Names accepted by --moea ("none" turns the stage off).
const std::vector<std::string>& moea_algorithms();

struct MoeaOptions {
  std::string algorithm = "nsga2";  ///< nsga2 | moead | nspso (pagmo2)
  int population = 32;              ///< individuals; NSGA-II needs a multiple of 4 (>= 8)
  long budget = 0;                  ///< new evaluations (distinct gain sets) the stage may add
  std::uint64_t seed = 1;           ///< pagmo's seed (and the top-up sample's)
  bool IsValid(std::string* why) const;
};

/// The two objectives the stage minimises for a record: log10 of the
/// normalised track and chatter (the front's axes, in the knee's log10
/// space; a term <= 0 is taken as 1e-300). A record the front may not hold
/// (front_eligible: failed, non-finite, over the torque bound, unverified
/// when required) gets the same penalty in both: 1e3 plus its relative
/// torque excess plus 1 if unverified; a failed simulation 1e6.
std::array<double, 2> moea_objectives(const ObjectiveSpec& spec, const RecordHead& r);

/// The stage. Its first population is the best `population` records already
/// in the space (non-dominated sorting and crowding, pagmo::select_best_N_mo:
/// the grid and sweeps of the studies become the starting population),
/// topped up by a seeded Latin hypercube sample; then generations until the
/// budget is spent (or three generations add nothing new). Gain sets the
/// engine refuses (budget, time limit, interrupt) get 1e9 and end the stage.
/// Same seed, same records at any thread count.
StageReport moea_stage(Engine& engine, const ParameterSpace& space, const MoeaOptions& options);

/// The hypervolume a front dominates, in the axes the front is judged in.
struct Hypervolume {
  double value = 0.0;               ///< area dominated by the points inside the reference box [axes' units^2]
  std::string axes = "log10";       ///< "log10": log10(track), log10(chatter) of the normalised terms
  Point2 reference_point;           ///< in the axes (log10 of the normalised terms)
  std::size_t points = 0;           ///< points strictly inside the reference box (the others add nothing)
};
/// The fixed reference point of the tuner's hypervolume, as normalised terms:
/// 10 x the paper gains' tracking error and 10 x their chattering, i.e.
/// (1, 1) in the log10 axes. Fixed (not taken from the run), so that
/// hypervolumes of different runs, and of a dense ground truth, compare.
inline constexpr Point2 kHypervolumeReference{10.0, 10.0};
/// pagmo::hypervolume of the (track, chatter) points (normalised terms; points
/// with a non-finite or non-positive term are left out) in log10 axes, with
/// the reference point `reference` given as normalised terms.
Hypervolume hypervolume_log10(const std::vector<Point2>& points, Point2 reference = kHypervolumeReference);

}  // namespace switchtune::tuning
