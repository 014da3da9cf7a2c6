#pragma once
/// @file trace.hpp
/// What a simulation records: one row per control sample and one entry per
/// event (constraint switch or reference vertex).

#include <string>
#include <vector>

#include "switchtune/core/large_block.hpp"
#include "switchtune/core/types.hpp"

namespace switchtune {

/// State of the closed loop at control sample k (state at t_k, tau_k, Bhat_k).
struct Sample {
  double t = 0.0;       ///< [s]
  double sigma = 1.0;   ///< contact mode (1, 2, ...; x.5 = held in a corner)
  Vec q, dq;            ///< true joint state [rad], [rad/s]
  Vec qm, dqm;          ///< measured joint state (sensor output)
  Vec qd, dqd, ddqd;    ///< joint reference
  Vec e, de;            ///< q~ = q - qd, dq~ (true)
  Vec s, se;            ///< s = dq~ + gamma q~ and s_eps (true state)
  Vec se_meas;          ///< s_eps as the controller computed it from the measured state
  Vec bhat;             ///< Bhat_k [N m]
  Vec tau;              ///< tau_k held over [t_k, t_k+1) [N m]
  Vec f;                ///< f_sigma = J' D' lambda at t_k with tau_k [N m]
  double lambda[2] = {0.0, 0.0};  ///< multipliers of the active rows [N]
  TaskVec p, pd;        ///< tool point actual and desired, Trace::d entries each [m]
  double phi = 0.0;     ///< largest |phi| of the active constraints [m]
  /// Lyapunov function of SPEC section 6 [J]: 0 from the simulator, set after
  /// the run by fill_lyapunov (lyapunov_function.hpp), once the bound B is known.
  double V = 0.0;
};

enum class EventKind { constraint_switch, reference };
std::string_view to_string(EventKind k);

/// A discrete event. For a switch, from/to are sigma values; for a reference
/// event they are the leg indices.
struct Event {
  double t = 0.0;
  EventKind kind = EventKind::constraint_switch;
  double from = 0.0, to = 0.0;
  Vec q;                   ///< configuration at the event
  Vec dq_minus, dq_plus;   ///< joint velocity before / after (impact)
  Vec dqd_minus, dqd_plus; ///< joint reference velocity before / after
  Vec bhat;                ///< Bhat at the event
  Vec f_plus;              ///< f_sigma just after the event (new mode, held tau) [N m]
};

struct Trace {
  int n = 0;  ///< number of joints
  int d = 2;  ///< task-space dimension: entries of each sample's p and pd (2 planar, 3 spatial)
  /// One per control sample; a long trace is mapped in huge pages (large_block.hpp).
  std::vector<Sample, LargeBlockAllocator<Sample>> samples;
  std::vector<Event> events;
};

}  // namespace switchtune
