#pragma once
/// @file lyapunov.hpp
/// The paper's common Lyapunov function (SPEC section 6) and its bound policy.
/// It belongs to verification, not to the simulation core: the core records
/// what happened, this says what V did.

#include "switchtune/core/simulator.hpp"
#include "switchtune/core/trace.hpp"

namespace switchtune {

/// V = 1/2 z' M(q) z + 1/(2 eta) sum (Bhat - B)^2 with z = s_eps (T3) or s
/// (T1, T2; T1 has no bound term), s = (dq - dqd) + gamma (q - qd), M of the plant.
double lyapunov_value(const SystemModel& sys, const Vec& q, const Vec& dq, const Vec& qd, const Vec& dqd, const Vec& bhat,
                      const Vec& bound);

/// The kinetic part 1/2 z' M(q) z alone: the part that carries integration
/// error (the bound term is exact and does not change across an event).
double lyapunov_kinetic(const SystemModel& sys, const Vec& q, const Vec& dq, const Vec& qd, const Vec& dqd);

/// The bound B used in V: `given` if set (one entry per joint), else the run's
/// own bound max |f_i| (samples and just after every event).
Vec lyapunov_bound(const Trace& trace, const std::optional<std::vector<double>>& given);

/// Fill Sample::V along a trace with the given per-joint bound.
void fill_lyapunov(const SystemModel& sys, const Vec& bound, Trace& trace);

}  // namespace switchtune
