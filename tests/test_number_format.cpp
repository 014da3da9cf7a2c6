// The one number format of the CSV and text files (io/number_format.hpp:
// append_number, number_text):
// every double is written as the shortest decimal that reads back as the
// identical bits (std::from_chars and strtod), NaN stays NaN, the spellings
// of integers and of non-finite values are those the readers expect.
#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "switchtune/io/integer_text.hpp"
#include "switchtune/io/output.hpp"

namespace {

std::string fmt(double v) {
  std::string s;
  switchtune::append_number(s, v);
  return s;
}

// Parses as the CSV readers do: "nan"/"inf" spellings, else from_chars; and
// checks strtod agrees.
double parse(const std::string& s) {
  double v = 0.0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  EXPECT_TRUE(r.ec == std::errc() && r.ptr == s.data() + s.size()) << "from_chars cannot read \"" << s << "\"";
  char* end = nullptr;
  const double w = std::strtod(s.c_str(), &end);
  EXPECT_EQ(end, s.c_str() + s.size()) << "strtod cannot read \"" << s << "\"";
  EXPECT_TRUE(std::bit_cast<std::uint64_t>(v) == std::bit_cast<std::uint64_t>(w) || (std::isnan(v) && std::isnan(w))) << s;
  return v;
}

void expect_round_trip(double v) {
  const std::string s = fmt(v);
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s.find_first_of(",\n "), std::string::npos) << s;
  const double back = parse(s);
  if (std::isnan(v)) {
    EXPECT_TRUE(std::isnan(back)) << s;
  } else {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(v))
        << "\"" << s << "\" does not read back as the written double";
  }
}

}  // namespace

TEST(NumberFormatTest, RandomDoublesRoundTripBitForBit) {
  std::mt19937_64 rng(20240615);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> expo(-330, 310);
  for (int k = 0; k < 200000; ++k) {
    // Every bit pattern (subnormals, huge, tiny, NaN payloads, inf), and values
    // of ordinary size as a trace holds them.
    expect_round_trip(std::bit_cast<double>(rng()));
    expect_round_trip(unit(rng) * std::pow(10.0, expo(rng)));
    expect_round_trip(unit(rng) * 100.0);
    if (::testing::Test::HasFailure()) FAIL() << "stopped at iteration " << k;
  }
}

TEST(NumberFormatTest, EdgeValuesRoundTrip) {
  using L = std::numeric_limits<double>;
  for (double v : {0.0, -0.0, 1.0, -1.0, 0.1, 1.0 / 3.0, 1e-5, 1e22, 1e23, 123456789012345678.0, L::min(), -L::min(),
                   L::denorm_min(), -L::denorm_min(), L::max(), -L::max(), L::epsilon(), 2.2250738585072009e-308,
                   std::nextafter(1.0, 2.0), std::nextafter(0.0, 1.0), 4.1667, 8.333333333333334})
    expect_round_trip(v);
  expect_round_trip(L::quiet_NaN());
  expect_round_trip(L::infinity());
  expect_round_trip(-L::infinity());
}

TEST(NumberFormatTest, SpellingsAreThoseTheReadersExpect) {
  using L = std::numeric_limits<double>;
  // Integers (sigma, from/to) print as integers, as with "%.10g".
  EXPECT_EQ(fmt(1.0), "1");
  EXPECT_EQ(fmt(2.0), "2");
  EXPECT_EQ(fmt(1.5), "1.5");
  EXPECT_EQ(fmt(0.0), "0");
  EXPECT_EQ(fmt(-0.0), "-0");
  EXPECT_EQ(fmt(-3.0), "-3");
  // Non-finite values: one spelling of NaN whatever its sign bit (the readers,
  // reproduce/figures.cpp and gnuplot's `missing 'nan'`, know "nan" only).
  EXPECT_EQ(fmt(L::quiet_NaN()), "nan");
  EXPECT_EQ(fmt(-L::quiet_NaN()), "nan");
  EXPECT_EQ(fmt(L::infinity()), "inf");
  EXPECT_EQ(fmt(-L::infinity()), "-inf");
  // Shortest: no padding digits, and more digits than "%.10g" where needed.
  EXPECT_EQ(fmt(0.1), "0.1");
  EXPECT_EQ(fmt(1e-5), "1e-05");
  EXPECT_EQ(fmt(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(fmt(-L::min()).size(), 24u);  // the longest shortest form fits the writer's room
  // Appends, does not replace.
  std::string s = "x=";
  switchtune::append_number(s, 2.5);
  EXPECT_EQ(s, "x=2.5");
}

// trace_csv writes every number of a trace so that it reads back identically.
TEST(NumberFormatTest, TraceCsvRoundTripsEveryCell) {
  switchtune::Trace tr;
  tr.n = 2;
  std::mt19937_64 rng(7);
  std::vector<double> written;
  auto next = [&] {
    const double v = std::bit_cast<double>(rng());
    written.push_back(v);
    return v;
  };
  // The measured columns (qm, dqm, sem) are copied as text when they repeat
  // q, dq, se bit for bit: make them equal, one bit off, of the other sign
  // (0 and -0 included), NaN payloads, or unrelated.
  auto measured = [&](double truth, int k, int i) {
    double v = 0.0;
    switch ((k + i) % 6) {
      case 0: v = truth; break;
      case 1: v = std::nextafter(truth, INFINITY); break;
      case 2: v = -truth; break;
      case 3: v = truth == 0.0 ? -truth : truth; break;
      case 4: v = std::bit_cast<double>(std::bit_cast<std::uint64_t>(truth) ^ 1u); break;
      default: v = std::bit_cast<double>(rng()); break;
    }
    written.push_back(v);
    return v;
  };
  for (int k = 0; k < 300; ++k) {
    switchtune::Sample s;
    s.t = next();
    s.sigma = next();
    for (switchtune::Vec* v : {&s.q, &s.dq, &s.qd, &s.dqd, &s.ddqd, &s.e, &s.s, &s.se, &s.bhat, &s.tau, &s.f}) {
      v->resize(2);
      for (int i = 0; i < 2; ++i) (*v)[i] = k % 7 == 3 ? (i ? -0.0 : 0.0) : k % 7 == 5 ? std::bit_cast<double>(0x7ff8000000000001ull + i) : next();
      if (k % 7 == 3 || k % 7 == 5)
        for (int i = 0; i < 2; ++i) written.push_back((*v)[i]);
    }
    const switchtune::Vec* src[] = {&s.q, &s.dq, &s.se};
    switchtune::Vec* dst[] = {&s.qm, &s.dqm, &s.se_meas};
    for (int j = 0; j < 3; ++j) {
      dst[j]->resize(2);
      for (int i = 0; i < 2; ++i) (*dst[j])[i] = measured((*src[j])[i], k + j, i);
    }
    s.lambda[0] = next(), s.lambda[1] = next();
    const double x = next(), y = next(), xd = next(), yd = next();
    s.p = switchtune::Vec2(x, y), s.pd = switchtune::Vec2(xd, yd);
    s.phi = next(), s.V = next();
    tr.samples.push_back(s);
  }
  const std::string csv = switchtune::trace_csv(tr);
  std::size_t pos = csv.find('\n') + 1, k = 0;
  while (pos < csv.size()) {
    const std::size_t end = csv.find_first_of(",\n", pos);
    ASSERT_NE(end, std::string::npos);
    ASSERT_LT(k, written.size());
    const double back = parse(csv.substr(pos, end - pos));
    if (std::isnan(written[k])) {
      EXPECT_TRUE(std::isnan(back)) << "cell " << k;  // a NaN's sign bit is not kept: "nan" for both
    } else
      EXPECT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(written[k])) << "cell " << k;
    ++k;
    pos = end + 1;
  }
  EXPECT_EQ(k, written.size());
}

// The task-space columns of trace.csv: x, y, xd, yd for a planar trace (d = 2,
// the paper's columns, unchanged), and x, y, z, xd, yd, zd when d = 3, each
// holding the sample's p and pd entry by entry.
TEST(NumberFormatTest, TraceCsvTaskColumnsAreXYPlanarAndXYZSpatial) {
  for (int d : {2, 3}) {
    SCOPED_TRACE(testing::Message() << "d = " << d);
    switchtune::Trace tr;
    tr.n = 1;
    tr.d = d;
    switchtune::Sample s;
    s.q = s.dq = s.qd = s.dqd = s.ddqd = s.e = s.s = s.se = s.bhat = s.tau = s.f = s.qm = s.dqm = s.se_meas =
        switchtune::Vec::Zero(1);
    s.p.resize(d);
    s.pd.resize(d);
    for (int a = 0; a < d; ++a) s.p[a] = 1.5 + a, s.pd[a] = -0.25 - a;
    s.phi = 7.0, s.V = 8.0;
    tr.samples.push_back(s);
    const std::string csv = switchtune::trace_csv(tr);
    const std::string header = csv.substr(0, csv.find('\n'));
    const std::string row = csv.substr(csv.find('\n') + 1);
    const std::string tail = d == 2 ? ",lambda,lambda2,x,y,xd,yd,phi,V" : ",lambda,lambda2,x,y,z,xd,yd,zd,phi,V";
    ASSERT_GE(header.size(), tail.size());
    EXPECT_EQ(header.substr(header.size() - tail.size()), tail) << header;
    const std::string values = d == 2 ? ",0,0,1.5,2.5,-0.25,-1.25,7,8\n" : ",0,0,1.5,2.5,3.5,-0.25,-1.25,-2.25,7,8\n";
    ASSERT_GE(row.size(), values.size());
    EXPECT_EQ(row.substr(row.size() - values.size()), values) << row;
  }
}

// number_text: the same text as append_number, and with a given number of
// significant digits printf's %.*g but the non-finite spellings of the rest.
TEST(NumberFormatTest, NumberTextIsTheOneFormatter) {
  using L = std::numeric_limits<double>;
  for (double v : {0.0, -0.0, 1.0, -3.0, 0.1, 1e-5, 0.1 + 0.2, L::max(), -L::min(), L::denorm_min(), L::infinity(),
                   -L::infinity(), L::quiet_NaN(), -L::quiet_NaN()})
    EXPECT_EQ(switchtune::number_text(v), fmt(v));
  EXPECT_EQ(switchtune::number_text(L::quiet_NaN()), "nan");
  EXPECT_EQ(switchtune::number_text(-L::quiet_NaN()), "nan");
  EXPECT_EQ(switchtune::number_text(L::infinity()), "inf");
  EXPECT_EQ(switchtune::number_text(-L::infinity()), "-inf");
  EXPECT_EQ(switchtune::number_text(-0.0), "-0");
  for (double v : {1.0 / 3.0, -2.5e-300, 6.02214076e23, 123456789.0}) {
    const std::string s = switchtune::number_text(v);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(parse(s)), std::bit_cast<std::uint64_t>(v)) << s;
  }
  // With significant digits: printf's %.*g for finite values.
  char b[64];
  for (int digits : {1, 3, 6, 10, 17})
    for (double v : {0.0, -0.0, 1.0, 0.1 + 0.2, 1.0 / 3.0, -2.5e-300, 6.02214076e23}) {
      std::snprintf(b, sizeof b, "%.*g", digits, v);
      EXPECT_EQ(switchtune::number_text(v, digits), b) << v << " with " << digits << " digits";
    }
  EXPECT_EQ(switchtune::number_text(-L::quiet_NaN(), 10), "nan");  // printf would say "-nan"
  EXPECT_EQ(switchtune::number_text(L::quiet_NaN(), 6), "nan");
  EXPECT_EQ(switchtune::number_text(-L::infinity(), 6), "-inf");
}

// Integers read strictly (io/integer_text.hpp): every value of the type reads
// back from its decimal text; one past either end is out of range, never
// wrapped or clamped; anything but a whole decimal is refused.
namespace {

template <class T>
void integers_round_trip(std::mt19937_64& rng) {
  using L = std::numeric_limits<T>;
  std::vector<T> values{L::min(), L::max(), T(0), T(1), static_cast<T>(L::max() - 1)};
  for (int k = 0; k < 2000; ++k) values.push_back(static_cast<T>(rng()));
  for (const T v : values) {
    T back{};
    EXPECT_EQ(switchtune::parse_integer(std::to_string(v), back), std::nullopt) << v;
    EXPECT_EQ(back, v);
  }
}

TEST(IntegerTextTest, EveryValueReadsBackAndNothingWrapsOrClamps) {
  std::mt19937_64 rng(64);
  integers_round_trip<std::uint64_t>(rng);
  integers_round_trip<std::int64_t>(rng);
  integers_round_trip<int>(rng);
  std::uint64_t u = 7;
  EXPECT_EQ(switchtune::parse_integer("18446744073709551616", u), "out of range [0, 18446744073709551615]");
  EXPECT_EQ(switchtune::parse_integer("-1", u), "must be >= 0");
  EXPECT_EQ(u, 7u) << "a refused text leaves the value";
  EXPECT_EQ(switchtune::parse_integer("-0", u), std::nullopt);
  EXPECT_EQ(u, 0u);
  EXPECT_EQ(switchtune::parse_integer("+12", u), std::nullopt);
  EXPECT_EQ(u, 12u);
  int i = 0;
  EXPECT_EQ(switchtune::parse_integer("2147483648", i), "out of range [-2147483648, 2147483647]");
  EXPECT_EQ(switchtune::parse_integer("-2147483649", i), "out of range [-2147483648, 2147483647]");
  for (const char* bad : {"", "+", "++1", "1e3", "1.0", " 1", "1 ", "0x10", "12abc", "-", "--1", "-x"})
    EXPECT_EQ(switchtune::parse_integer(bad, u), "expected an integer") << "'" << bad << "'";
}

}  // namespace
