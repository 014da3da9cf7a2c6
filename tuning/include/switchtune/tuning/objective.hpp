#pragma once
/// @file objective.hpp
/// What the tuner optimises (SPEC sections 5 and 7) and the record of one
/// evaluation, as written to evaluations.csv.
///
/// Terms are normalised by the paper's gains' values on the same scenario:
///   track   = sum_i e_rms_settled_i / sum_i e_rms_settled_i(paper gains)
///   chatter = sum_i c_i / sum_i c_i(paper gains), c = tv_tau (default) or
///             hf_power_share (both on the settled window; switch_rate is
///             reported but is not an objective: it is piecewise constant in
///             the gains, see from_string)
/// so 1 means "as the paper's gains". Objectives:
///   weighted:    J = w_track * track + w_chatter * chatter
///   constrained: J = chatter, subject to the tracking bound
///                sum_i e_rms_settled_i / n <= max_track [rad]
/// Hard constraints: the simulation succeeds, max |tau_i| <= max_torque (if
/// set), the tracking bound (if set), and the verifier's verdict (if
/// required). An infeasible point gets J + penalty (documented in README).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "switchtune/core/evaluation.hpp"
#include "switchtune/core/verdict.hpp"
#include "switchtune/io/csv.hpp"

namespace switchtune::tuning {

/// The chattering metrics a tuner may optimise: continuous in the gains (SPEC section 5).
enum class ChatterMetric { tv_tau, hf_power_share };
enum class ObjectiveKind { weighted, constrained };
std::string_view to_string(ChatterMetric m);
std::string_view to_string(ObjectiveKind k);
/// Parse a chattering objective. false for anything else, with `why` saying
/// what to choose; for "switch_rate" (a reported metric) also why it is not an
/// objective.
bool from_string(std::string_view s, ChatterMetric& out, std::string* why = nullptr);
bool from_string(std::string_view s, ObjectiveKind& out, std::string* choices = nullptr);

struct ObjectiveSpec {
  ObjectiveKind kind = ObjectiveKind::weighted;
  double w_track = 1.0, w_chatter = 1.0;   ///< >= 0, not both 0
  ChatterMetric chatter = ChatterMetric::tv_tau;
  std::optional<double> max_track;         ///< mean settled RMS error bound [rad]; required for constrained
  std::optional<double> max_torque;        ///< max |tau_i| bound [N m]
  bool require_verified = false;
  /// Normalisers: the paper's gains' sums on this scenario (set by the tuner).
  double ref_track = 1.0, ref_chatter = 1.0;
  double penalty = 100.0;                  ///< added per violated hard constraint (plus its relative size)
  bool IsValid(std::string* why) const;
};

/// The raw metric sums the terms are made of.
double track_sum(const Metrics& m);
double chatter_sum(const Metrics& m, ChatterMetric c);

/// One evaluation: the gains, the outcome, the metrics, the objective terms.
struct EvalRecord {
  std::string stage;               ///< "reference", "grid", "sweep_gamma", "global", "local", "ceres", ...
  std::string sensors = "ideal";   ///< ideal | encoder
  Gains gains;
  std::string status = "ok";       ///< SimulationStatus name
  std::string reason;              ///< why infeasible (empty if feasible)
  Metrics metrics;
  double track = 0.0, chatter = 0.0, objective = 0.0;
  bool feasible = false;
  std::optional<Verdict> verdict;  ///< the verifier's on the fast trace; nullopt if not computed
  std::vector<Check> failed_checks;  ///< the checks it failed (evaluations.csv: ';'-separated names)
  bool ok() const { return status == "ok"; }
};

/// Fill track, chatter, objective, feasible and reason of `r` from its metrics
/// and status (and verdict, if the spec requires it).
void score(const ObjectiveSpec& spec, EvalRecord& r);

/// The sizes of a record's vectors: joints n (mb, per-joint metrics) and
/// task-space axes d (per-axis metrics: columns _x, _y, and _z when d = 3).
struct RecordShape {
  int joints = 2;
  int axes = 2;
  RecordShape(int joints_, int axes_ = 2) : joints(joints_), axes(axes_) {}
  auto operator<=>(const RecordShape&) const = default;
};

/// evaluations.csv (and the sweep/grid/pareto files): header, one row per
/// record. Parameters by their scenario keys (gamma,epsilon,kd,eta,mb1..mbn),
/// every metric per joint with a joint suffix as in trace.csv. Numbers are
/// written shortest-round-trip, so reading them back gives the same doubles.
std::string records_csv(const std::vector<EvalRecord>& records, RecordShape shape,
                        const std::vector<std::string>& extra_columns = {},
                        const std::vector<std::vector<std::string>>& extra_values = {});
/// The same file from rows made elsewhere, handed to `put` in order in pieces
/// of `rows_per_piece` rows (the first with the header): for i < count,
/// `row(i, out)` appends row i (no newline) to `out`, as record_row makes it.
/// The tuner streams evaluations.csv this way from its record files, with no
/// record and not the whole text in memory.
void stream_rows_csv(std::size_t count, RecordShape shape, const std::function<void(std::size_t, std::string&)>& row,
                     const std::function<void(std::string_view)>& put, const std::vector<std::string>& extra_columns = {},
                     const std::vector<std::vector<std::string>>& extra_values = {}, std::size_t rows_per_piece = 256);
/// One record's row of evaluations.csv (no newline), and the record of a row
/// (exact: parse_record_row(record_row(r)) formats back to the same row).
/// @throws InputError starting with `where` on a malformed row.
std::string record_row(const EvalRecord& r, RecordShape shape);
EvalRecord parse_record_row(const std::string& line, RecordShape shape, const std::string& where);
/// A row cannot tell an empty metric vector (a failed run has none) from one
/// of NaNs: parse_record_row gives NaNs. Bit k of the mask says that the k-th
/// metric vector of the columns is empty; clear_metric_vectors empties those
/// again (the record store keeps the mask beside each row).
std::uint32_t empty_metric_vectors(const Metrics& m);
void clear_metric_vectors(Metrics& m, std::uint32_t mask);
/// Read records back (for --resume). @throws InputError naming the file,
/// line and column on a malformed file.
std::vector<EvalRecord> parse_records_csv(const std::string& text, const std::string& source, RecordShape shape);

/// Shortest round-trip decimal text of a double: io's number_text (number_format.hpp).
std::string num(double v);

}  // namespace switchtune::tuning
