#include "switchtune/io/trace_csv.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <deque>
#include <future>
#include <thread>
#include <vector>

#include "switchtune/io/number_format.hpp"

namespace switchtune {

namespace {

// Rows of numbers, each formatted into a row buffer (sized for the worst
// case: a number and its separator at most kMaxNumberChars + 1 characters)
// and appended to a string reserved for the typical size: no stream, no
// zero-filled worst-case string, rarely a reallocation.
class CsvOut {
 public:
  /// At most `row_numbers` numbers and `text_chars` characters of text cells
  /// (with their separators) in a row; `rows` rows expected.
  CsvOut(std::string header, std::size_t row_numbers, std::size_t rows, std::size_t text_chars = 0)
      : s_(std::move(header)), row_(row_numbers * (kMaxNumberChars + 1) + text_chars + 1) {
    s_.reserve(s_.size() + rows * (row_numbers * kTypicalNumberChars + text_chars + 1));
    p_ = row_.data();
  }
  void num(double v) { p_ = write_number(p_, v); }
  void sep_num(double v) { *p_++ = ','; p_ = write_number(p_, v); }
  /// Where the next character of this row goes (valid until end_row).
  const char* mark() const { return p_; }
  /// A separator and a copy of text [b, e) already written in this row.
  void sep_copy(const char* b, const char* e) {
    *p_++ = ',';
    std::memmove(p_, b, static_cast<std::size_t>(e - b));
    p_ += e - b;
  }
  void sep_text(std::string_view t) {  // its separator and characters count in text_chars
    *p_++ = ',';
    for (char c : t) *p_++ = c;
  }
  void end_row() {
    *p_++ = '\n';
    s_.append(row_.data(), p_);
    p_ = row_.data();
  }
  std::string take() { return std::move(s_); }

 private:
  static constexpr std::size_t kTypicalNumberChars = 18;  // a paper trace averages 16.4 with the comma
  std::string s_;
  std::vector<char> row_;
  char* p_ = nullptr;
};

void cols(std::string& os, const char* name, int n) {
  for (int i = 1; i <= n; ++i) {
    os += ',';
    os += name;
    os += std::to_string(i);
  }
}

}  // namespace

namespace {
// Rows [b, e) of trace.csv after `head`.
std::string trace_rows(std::string head, const Trace& tr, std::size_t b, std::size_t e) {
  const int n = tr.n;
  const int d = tr.d;
  CsvOut os(std::move(head), 2 + 14 * static_cast<std::size_t>(n) + 4 + 2 * static_cast<std::size_t>(d), e - b);
  for (std::size_t k = b; k < e; ++k) {
    const Sample& s = tr.samples[k];
    os.num(s.t);
    os.sep_num(s.sigma);
    const Vec* vs[] = {&s.q, &s.dq, &s.qd, &s.dqd, &s.ddqd, &s.e, &s.s, &s.se, &s.bhat, &s.tau, &s.f, &s.qm, &s.dqm, &s.se_meas};
    // With ideal sensors the measured state is the true one: qm, dqm and sem
    // (vectors 11, 12, 13) repeat q, dq and se (0, 1, 7) bit for bit, and the
    // text of a double depends on its bits only, so it is copied, not
    // formatted again (a sixth of a paper trace's numbers).
    constexpr int kSource[3] = {0, 1, 7};
    const char* text[3][kMaxJoints][2];  // where q, dq, se of this row were written
    for (int v = 0; v < 14; ++v) {
      const int from = v - 11;  // >= 0: qm, dqm, sem
      const int to = v == 0 ? 0 : v == 1 ? 1 : v == 7 ? 2 : -1;
      for (int i = 0; i < n; ++i) {
        const double x = (*vs[v])[i];
        if (from >= 0 && std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>((*vs[kSource[from]])[i])) {
          os.sep_copy(text[from][i][0], text[from][i][1]);
          continue;
        }
        const char* b = os.mark() + 1;  // after the separator
        os.sep_num(x);
        if (to >= 0) text[to][i][0] = b, text[to][i][1] = os.mark();
      }
    }
    // lambda, lambda2, the tool point (x, y[, z]), the desired one (xd, yd[, zd]), phi, V.
    os.sep_num(s.lambda[0]);
    os.sep_num(s.lambda[1]);
    for (int a = 0; a < d; ++a) os.sep_num(s.p[a]);
    for (int a = 0; a < d; ++a) os.sep_num(s.pd[a]);
    os.sep_num(s.phi);
    os.sep_num(s.V);
    os.end_row();
  }
  return os.take();
}
}  // namespace

std::size_t trace_csv_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

namespace {
// The task-space columns are x, y (xd, yd) for a planar robot; z (zd) only when d = 3.
std::string trace_header(int n, int d) {
  std::string header = "t,sigma";
  const char* names[] = {"q", "dq", "qd", "dqd", "ddqd", "e", "s", "se", "Bhat", "tau", "f", "qm", "dqm", "sem"};
  for (const char* nm : names) cols(header, nm, n);
  header += d == 3 ? ",lambda,lambda2,x,y,z,xd,yd,zd,phi,V\n" : ",lambda,lambda2,x,y,xd,yd,phi,V\n";
  return header;
}
}  // namespace

void stream_trace_csv(const Trace& tr, const std::function<void(std::string_view)>& put, std::size_t threads,
                      std::size_t chunk_rows) {
  const std::size_t rows = tr.samples.size();
  chunk_rows = std::max<std::size_t>(chunk_rows, 1);
  const std::size_t pieces = std::max<std::size_t>(1, (rows + chunk_rows - 1) / chunk_rows);
  threads = std::clamp<std::size_t>(threads, 1, 64);
  // Piece c: its rows after its head (the header for the first), in a buffer
  // handed back for reuse once written (its pages are already mapped).
  auto piece = [&tr, rows, chunk_rows](std::size_t c, std::string buf) {
    buf.clear();
    if (c == 0) buf = trace_header(tr.n, tr.d);
    return trace_rows(std::move(buf), tr, std::min(rows, c * chunk_rows), std::min(rows, (c + 1) * chunk_rows));
  };
  std::vector<std::string> spare;
  if (threads == 1 || pieces == 1) {
    std::string buf;
    for (std::size_t c = 0; c < pieces; ++c) {
      buf = piece(c, std::move(buf));
      put(buf);
    }
    return;
  }
  std::deque<std::future<std::string>> inflight;  // pieces next, next + 1, ... in order
  std::size_t launched = 0;
  auto launch = [&] {
    std::string buf;
    if (!spare.empty()) buf = std::move(spare.back()), spare.pop_back();
    // async | deferred: where no thread can be started the piece runs at get().
    inflight.push_back(std::async(std::launch::async | std::launch::deferred,
                                  [&piece, c = launched, b = std::move(buf)]() mutable { return piece(c, std::move(b)); }));
    ++launched;
  };
  while (launched < pieces && inflight.size() < threads) launch();
  while (!inflight.empty()) {
    std::string s = inflight.front().get();
    inflight.pop_front();
    if (launched < pieces) launch();
    put(s);  // may throw: the futures left finish in their destructors
    spare.push_back(std::move(s));
  }
}

std::string trace_csv(const Trace& tr, std::size_t threads) {
  std::string out;
  stream_trace_csv(
      tr,
      [&out, &tr](std::string_view p) {
        if (out.empty()) out.reserve(p.size() * (tr.samples.size() / kTraceCsvChunkRows + 1) + p.size() / 8);  // the first piece's rate
        out += p;
      },
      threads);
  return out;
}

std::string events_csv(const Trace& tr) {
  const int n = tr.n;
  const std::size_t nn = static_cast<std::size_t>(n);
  std::string header = "t,kind,from,to";
  for (const char* nm : {"dq", "dqd"})
    for (const char* side : {"_minus", "_plus"})
      for (int i = 1; i <= n; ++i) {
        header += ',';
        header += nm;
        header += std::to_string(i);
        header += side;
      }
  header += '\n';
  std::size_t text_chars = 0;
  for (EventKind k : {EventKind::constraint_switch, EventKind::reference}) text_chars = std::max(text_chars, 1 + to_string(k).size());
  CsvOut os(std::move(header), 3 + 4 * nn, tr.events.size(), text_chars);
  for (const Event& e : tr.events) {
    os.num(e.t);
    os.sep_text(to_string(e.kind));
    os.sep_num(e.from);
    os.sep_num(e.to);
    for (const Vec* v : {&e.dq_minus, &e.dq_plus, &e.dqd_minus, &e.dqd_plus})
      for (int i = 0; i < n; ++i) os.sep_num((*v)[i]);
    os.end_row();
  }
  return os.take();
}

}  // namespace switchtune
