#include "switchtune/core/types.hpp"

#include <algorithm>
#include <array>
#include <vector>
#include <utility>

namespace switchtune {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

namespace {

template <class E, std::size_t N>
using Table = std::array<std::pair<E, std::string_view>, N>;

constexpr Table<CoriolisModel, 2> kCoriolis{{{CoriolisModel::christoffel, "christoffel"},
                                             {CoriolisModel::paper_eq61, "paper_eq61"}}};
constexpr Table<ControllerType, 4> kController{{{ControllerType::none, "none"},
                                                {ControllerType::sliding_mode, "sliding_mode"},
                                                {ControllerType::adaptive, "adaptive"},
                                                {ControllerType::robust_adaptive, "robust_adaptive"}}};
constexpr Table<ReferenceKind, 2> kReference{{{ReferenceKind::paper, "paper"}, {ReferenceKind::smoothed, "smoothed"}}};
constexpr Table<ElbowBranch, 2> kElbow{{{ElbowBranch::positive, "positive"}, {ElbowBranch::negative, "negative"}}};
constexpr Table<IntegratorKind, 2> kIntegrator{{{IntegratorKind::accurate, "accurate"}, {IntegratorKind::fast, "fast"}}};
constexpr Table<VelocityEstimate, 2> kVelocity{{{VelocityEstimate::ideal, "ideal"},
                                                {VelocityEstimate::difference, "difference"}}};

template <class E, std::size_t N>
std::string_view name_of(const Table<E, N>& t, E v) {
  for (const auto& [e, s] : t)
    if (e == v) return s;
  return "?";
}

template <class E, std::size_t N>
bool parse(const Table<E, N>& t, std::string_view s, E& out, std::string* choices) {
  for (const auto& [e, name] : t)
    if (name == s) {
      out = e;
      return true;
    }
  if (choices) {
    choices->clear();
    for (const auto& [e, name] : t) {
      if (!choices->empty()) *choices += " | ";
      *choices += name;
    }
  }
  return false;
}

}  // namespace

std::string_view to_string(CoriolisModel v) { return name_of(kCoriolis, v); }
std::string_view to_string(ControllerType v) { return name_of(kController, v); }
std::string_view to_string(ReferenceKind v) { return name_of(kReference, v); }
std::string_view to_string(ElbowBranch v) { return name_of(kElbow, v); }
std::string_view to_string(IntegratorKind v) { return name_of(kIntegrator, v); }
std::string_view to_string(VelocityEstimate v) { return name_of(kVelocity, v); }

bool from_string(std::string_view s, CoriolisModel& o, std::string* c) { return parse(kCoriolis, s, o, c); }
bool from_string(std::string_view s, ControllerType& o, std::string* c) { return parse(kController, s, o, c); }
bool from_string(std::string_view s, ReferenceKind& o, std::string* c) { return parse(kReference, s, o, c); }
bool from_string(std::string_view s, ElbowBranch& o, std::string* c) { return parse(kElbow, s, o, c); }
bool from_string(std::string_view s, IntegratorKind& o, std::string* c) { return parse(kIntegrator, s, o, c); }
bool from_string(std::string_view s, VelocityEstimate& o, std::string* c) { return parse(kVelocity, s, o, c); }

}  // namespace switchtune
