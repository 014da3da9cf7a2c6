#pragma once
/// @file record_store.hpp
/// Every evaluation record of a tune, in a file rather than in memory: one
/// evaluations.csv row per record in an unlinked file, and in memory only a
/// small head per record (what the search compares: objective, terms,
/// feasibility) and where its row is. A tune's memory then does not grow by a
/// whole record (~1.4 KiB: 21 metric vectors) per evaluation; full records are
/// read back, parsed from their row, when a stage or an output needs one.
///
/// The file is created with O_TMPFILE (or created and unlinked at once where
/// the file system has no O_TMPFILE): nothing is left behind, whatever ends
/// the process. Reads (operator[], row) are safe from several threads while
/// no thread writes.

#include <cstddef>
#include <cstdint>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include "switchtune/tuning/objective.hpp"

namespace switchtune::tuning {

/// The record file cannot be created, written or read (disk full, no such
/// folder, I/O error); the message names the folder and the reason.
class RecordFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What the search reads of a record without reading it back.
struct RecordHead {
  double objective = 0.0, track = 0.0, chatter = 0.0;
  double track_sum = 0.0;  ///< track_sum(metrics): the raw sum the tracking bound is on
  double tau_max = 0.0;    ///< max(0, max_i metrics.tau_max_i), NaN ignored (as score() compares it)
  bool ok = false, feasible = false;
  bool verified = false;   ///< verdict == Verdict::verified
  bool seeded = false;     ///< stage == "(seeded)"
  static RecordHead of(const EvalRecord& r);
};

class RecordStore {
 public:
  /// @param dir the folder of the record file ("" = $TMPDIR, else /tmp), which
  /// must exist; the file is created there at the first push.
  /// @param axes the task-space axes of the per-axis metrics (2 or 3).
  explicit RecordStore(std::string dir = "", int axes = 2);
  RecordStore(RecordStore&& o) noexcept;
  RecordStore& operator=(RecordStore&& o) noexcept;
  RecordStore(const RecordStore&) = delete;
  RecordStore& operator=(const RecordStore&) = delete;
  ~RecordStore();

  std::size_t size() const { return heads_.size(); }
  bool empty() const { return heads_.empty(); }
  /// Append a record; @returns its index. Every record of a store has the
  /// same number of joints (that of the first). @throws RecordFileError.
  std::size_t push(const EvalRecord& r);
  /// Replace record i (its new row is appended to the file).
  void replace(std::size_t i, const EvalRecord& r);
  /// Record i, read back. @throws RecordFileError.
  EvalRecord operator[](std::size_t i) const;
  EvalRecord front() const { return (*this)[0]; }
  const RecordHead& head(std::size_t i) const { return heads_.at(i); }
  /// Record i's evaluations.csv row (record_row's text, no newline).
  std::string row(std::size_t i) const;
  /// Every record, read back (tests and small runs).
  std::vector<EvalRecord> all() const;
  int joints() const { return joints_; }
  int axes() const { return axes_; }

  /// Records by value, in order (range-for).
  class iterator {
   public:
    using iterator_category = std::input_iterator_tag;
    using value_type = EvalRecord;
    using difference_type = std::ptrdiff_t;
    using pointer = void;
    using reference = EvalRecord;
    iterator(const RecordStore* s, std::size_t i) : s_(s), i_(i) {}
    EvalRecord operator*() const { return (*s_)[i_]; }
    iterator& operator++() { return ++i_, *this; }
    bool operator==(const iterator& o) const { return i_ == o.i_; }
    bool operator!=(const iterator& o) const { return i_ != o.i_; }

   private:
    const RecordStore* s_;
    std::size_t i_;
  };
  iterator begin() const { return {this, 0}; }
  iterator end() const { return {this, size()}; }

 private:
  struct Place {
    std::uint64_t offset;
    std::uint32_t length;
    std::uint32_t empty;  ///< empty_metric_vectors of the record (its row cannot say)
  };
  void open_file();
  std::string where() const;  ///< the folder, for messages
  Place write_row(const EvalRecord& r);
  std::string dir_;
  int fd_ = -1;
  int joints_ = -1;
  int axes_ = 2;
  std::uint64_t end_ = 0;
  std::vector<RecordHead> heads_;
  std::vector<Place> places_;
};

}  // namespace switchtune::tuning
