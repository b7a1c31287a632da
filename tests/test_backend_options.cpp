// BackendOptionReader: parsed, range-checked, recorded, and unknown or inapplicable keys refused; the
// contract's small parts (ProgressCallback, refusal_of, SolverSummary::brief_report).
#include <gtest/gtest.h>

#include <cmath>

#include "backend_options.hpp"
#include "solver.hpp"

namespace {
using sm::BackendOptionReader;

TEST(BackendOptions, DefaultsGivenValuesAndRecording) {
  BackendOptionReader r("demo", {{"a", "3"}, {"n", "7"}, {"mode", "fast"}});
  EXPECT_EQ(r.number("a", 1, 0, 10), 3);
  EXPECT_EQ(r.number("b", 1.5, 0, 10), 1.5);
  EXPECT_EQ(r.integer("n", 1, 0, 10), 7);
  EXPECT_EQ(r.choice("mode", "slow", {"slow", "fast"}), "fast");
  EXPECT_FALSE(r.number_or_auto("m", 0, 1).has_value());
  EXPECT_NO_THROW(r.finish());
  const auto& u = r.used();
  ASSERT_EQ(u.size(), 4u);
  EXPECT_EQ(u[0], std::make_pair(std::string("a"), std::string("3")));
  EXPECT_EQ(u[2], std::make_pair(std::string("n"), std::string("7")));
}

TEST(BackendOptions, BadValuesNameBackendKeyAndRange) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"a", "11"}}).number("a", 1, 0, 10); }).find("demo: option a=11"),
            std::string::npos);
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"a", "1x"}}).number("a", 1, 0, 10); }).find("not a number"),
            std::string::npos);
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"a", "nan"}}).number("a", 1, 0, 10); }).find("not a number"),
            std::string::npos);
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"n", "2.5"}}).integer("n", 1, 0, 10); }).find("integer"),
            std::string::npos);
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"m", "x"}}).choice("m", "a", {"a", "b"}); }).find("one of a, b"),
            std::string::npos);
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"a", "auto"}}).number("a", 1, 0, 10); }).find("not auto"),
            std::string::npos);
  EXPECT_EQ(BackendOptionReader("demo", {{"a", "auto"}}).number_or_auto("a", 0, 1), std::nullopt);
  // only plain decimal numbers: strtod's hexadecimal, infinity and leading spaces are refused
  for (const char* v : {"0x10", "inf", "infinity", " 1", "1 ", "1e", ".", "+", "1e400", "--1", "1.2.3", ""})
    EXPECT_NE(message([v] { BackendOptionReader("demo", {{"a", v}}).number("a", 1, 0, 1e300); }).find("not a number"),
              std::string::npos)
        << "'" << v << "'";
  for (const char* v : {"1", "+1", "-0", "1.", ".5", "1e3", "1E+3", "2.5e-3", "1e-320"})
    EXPECT_NO_THROW(BackendOptionReader("demo", {{"a", v}}).number("a", 1, -10, 1e300)) << v;
  // an open end of the range is shown open, not as the double next to it
  const double tiny = std::nextafter(0.0, 1.0), below_one = std::nextafter(1.0, 0.0);
  EXPECT_NE(message([&] { BackendOptionReader("demo", {{"a", "0"}}).number("a", 0.5, tiny, below_one); })
                .find("not a number in (0, 1)"),
            std::string::npos);
  EXPECT_NE(message([] { BackendOptionReader("demo", {{"a", "2"}}).number("a", 0.5, 0.5, 1); }).find("in [0.5, 1]"),
            std::string::npos);
  EXPECT_EQ(BackendOptionReader::interval(0, 1e9), "[0, 1e+09]");
  EXPECT_EQ(BackendOptionReader::interval(std::nextafter(1.0, 2.0), 1e30), "(1, 1e+30]");
  EXPECT_EQ(BackendOptionReader::interval(-1e-300, 0.99), "[-1e-300, 0.99]");
}

TEST(BackendOptions, AKeyGivenTwiceIsRefused) {
  try {
    BackendOptionReader r("demo", {{"a", "1"}, {"b", "2"}, {"a", "3"}});
    FAIL() << "a repeated key was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("demo: option a given twice (1, 3)"), std::string::npos) << e.what();
  }
  EXPECT_THROW(sm::refuse_repeated_options("ipopt", {{"tol", "1e-7"}, {"tol", "1e-7"}}), std::invalid_argument);
  EXPECT_NO_THROW(sm::refuse_repeated_options("ipopt", {{"tol", "1e-7"}, {"max_iter", "7"}}));
}

TEST(BackendOptions, UnreadKeyIsRefusedWithContext) {
  BackendOptionReader r("demo", {{"typo", "1"}});
  r.number("a", 1, 0, 10);
  try {
    r.finish("algorithm x");
    FAIL() << "unread key accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("demo: unknown option 'typo' (or it does not apply to algorithm x)"),
              std::string::npos)
        << e.what();
  }
}
using namespace sm;

// The progress callback: a callable returning nothing continues; one returning ProgressAction says so.
TEST(SolverContract, ProgressCallbackTakesBothKindsOfCallable) {
  ProgressCallback none;
  EXPECT_FALSE(none);
  EXPECT_EQ(none(IterationRecord{}), ProgressAction::Continue);
  int calls = 0;
  ProgressCallback counting = [&](const IterationRecord&) { ++calls; };
  EXPECT_TRUE(counting);
  EXPECT_EQ(counting(IterationRecord{}), ProgressAction::Continue);
  EXPECT_EQ(calls, 1);
  ProgressCallback stopping = [](const IterationRecord& r) {
    return r.iteration >= 3 ? ProgressAction::Stop : ProgressAction::Continue;
  };
  IterationRecord r;
  r.iteration = 2;
  EXPECT_EQ(stopping(r), ProgressAction::Continue);
  r.iteration = 3;
  EXPECT_EQ(stopping(r), ProgressAction::Stop);
  SolverOptions o;
  o.progress = nullptr;
  EXPECT_FALSE(o.progress);
}

TEST(SolverContract, RefusalOfGivesTheMessageOrNothing) {
  EXPECT_EQ(refusal_of([] {}), "");
  EXPECT_EQ(refusal_of([] { BackendOptionReader("demo", {{"typo", "1"}}).finish(); }), "demo: unknown option 'typo'");
  EXPECT_EQ(refusal_of([] { BackendOptionReader("demo", {{"a", "x"}}).number("a", 1, 0, 2); }),
            "demo: option a=x is not a number in [0, 2]");
}

TEST(SolverContract, BriefReportIsOneLineWithTheLimit) {
  SolverSummary s;
  s.backend = "demo";
  s.status = SolveStatus::IterationLimit;
  s.native_status = "MAXEVAL";
  s.iterations = 7;
  s.initial_objective = 2, s.final_objective = 1;
  s.end_state = EndState::FinalIterate;
  s.limit = SolveLimit::Evaluations, s.limit_value = 3000, s.limit_option = "max_evaluations";
  EXPECT_EQ(s.brief_report().find('\n'), std::string::npos);
  EXPECT_NE(s.brief_report().find("demo: iteration_limit (MAXEVAL), 7 it"), std::string::npos) << s.brief_report();
  EXPECT_NE(s.brief_report().find("evaluations limit max_evaluations=3000"), std::string::npos) << s.brief_report();
  s.limit = SolveLimit::None, s.status = SolveStatus::Stopped;
  EXPECT_EQ(s.brief_report().find("limit"), std::string::npos) << s.brief_report();
  EXPECT_NE(s.brief_report().find("stopped by the caller"), std::string::npos) << s.brief_report();
  EXPECT_STREQ(to_string(SolveLimit::Time), "time");
  EXPECT_STREQ(to_string(SolveStatus::Stopped), "stopped");
}
}  // namespace
