#include "switchtune/tuning/record_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <utility>

namespace switchtune::tuning {

RecordHead RecordHead::of(const EvalRecord& r) {
  RecordHead h;
  h.objective = r.objective;
  h.track = r.track;
  h.chatter = r.chatter;
  h.track_sum = tuning::track_sum(r.metrics);
  for (double t : r.metrics.tau_max) h.tau_max = std::max(h.tau_max, t);  // as score(): NaN never wins
  h.ok = r.ok();
  h.feasible = r.feasible;
  h.verified = r.verdict == Verdict::verified;
  h.seeded = r.stage == "(seeded)";
  return h;
}

RecordStore::RecordStore(std::string dir, int axes) : dir_(std::move(dir)), axes_(axes) {}

// A moved-from store is an empty store of the same folder.
RecordStore::RecordStore(RecordStore&& o) noexcept
    : dir_(o.dir_), fd_(std::exchange(o.fd_, -1)), joints_(std::exchange(o.joints_, -1)), axes_(o.axes_), end_(std::exchange(o.end_, 0)),
      heads_(std::move(o.heads_)), places_(std::move(o.places_)) {
  o.heads_.clear();
  o.places_.clear();
}

RecordStore& RecordStore::operator=(RecordStore&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    dir_ = o.dir_;
    fd_ = std::exchange(o.fd_, -1);
    joints_ = std::exchange(o.joints_, -1);
    axes_ = o.axes_;
    end_ = std::exchange(o.end_, 0);
    heads_ = std::move(o.heads_);
    places_ = std::move(o.places_);
    o.heads_.clear();
    o.places_.clear();
  }
  return *this;
}

RecordStore::~RecordStore() {
  if (fd_ >= 0) ::close(fd_);
}

std::string RecordStore::where() const {
  if (!dir_.empty()) return dir_;
  const char* t = std::getenv("TMPDIR");
  return t && *t ? t : "/tmp";
}

void RecordStore::open_file() {
  const std::string dir = where();
  int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd < 0 && (errno == EOPNOTSUPP || errno == EISDIR || errno == EINVAL)) {
    // No O_TMPFILE on this file system: a named file, unlinked at once.
    std::string name = dir + "/.switchtune-records-XXXXXX";
    fd = ::mkostemp(name.data(), O_CLOEXEC);
    if (fd >= 0) ::unlink(name.c_str());
  }
  if (fd < 0)
    throw RecordFileError(dir + ": cannot create the tuner's record file (the evaluations are kept there, not in memory): " +
                          std::strerror(errno));
  fd_ = fd;
}

RecordStore::Place RecordStore::write_row(const EvalRecord& r) {
  if (joints_ < 0) joints_ = static_cast<int>(r.gains.mb.size());
  if (static_cast<int>(r.gains.mb.size()) != joints_)
    throw std::invalid_argument("RecordStore: a record with " + std::to_string(r.gains.mb.size()) + " joints in a store of " +
                                std::to_string(joints_));
  if (fd_ < 0) open_file();
  const std::string text = record_row(r, {joints_, axes_});
  if (text.size() > std::numeric_limits<std::uint32_t>::max()) throw RecordFileError("RecordStore: a record row of " + std::to_string(text.size()) + " bytes");
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::pwrite(fd_, text.data() + done, text.size() - done, static_cast<off_t>(end_ + done));
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      throw RecordFileError(where() + ": cannot write the tuner's record file: " +
                            std::strerror(w < 0 ? errno : ENOSPC));
    done += static_cast<std::size_t>(w);
  }
  const Place p{end_, static_cast<std::uint32_t>(text.size()), empty_metric_vectors(r.metrics)};
  end_ += text.size();
  return p;
}

std::size_t RecordStore::push(const EvalRecord& r) {
  const Place p = write_row(r);
  places_.push_back(p);
  heads_.push_back(RecordHead::of(r));
  return heads_.size() - 1;
}

void RecordStore::replace(std::size_t i, const EvalRecord& r) {
  places_.at(i) = write_row(r);
  heads_[i] = RecordHead::of(r);
}

std::string RecordStore::row(std::size_t i) const {
  const Place p = places_.at(i);
  std::string text(p.length, '\0');
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::pread(fd_, text.data() + done, text.size() - done, static_cast<off_t>(p.offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw RecordFileError(where() + ": the tuner's record file: cannot read record " + std::to_string(i) + ": " +
                            (n < 0 ? std::strerror(errno) : "the file is shorter than written"));
    done += static_cast<std::size_t>(n);
  }
  return text;
}

EvalRecord RecordStore::operator[](std::size_t i) const {
  EvalRecord r = parse_record_row(row(i), {joints_, axes_}, where() + ": the tuner's record file, record " + std::to_string(i));
  clear_metric_vectors(r.metrics, places_.at(i).empty);
  return r;
}

std::vector<EvalRecord> RecordStore::all() const {
  std::vector<EvalRecord> v;
  v.reserve(size());
  for (std::size_t i = 0; i < size(); ++i) v.push_back((*this)[i]);
  return v;
}

}  // namespace switchtune::tuning
