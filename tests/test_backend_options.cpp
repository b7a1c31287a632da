// BackendOptionReader: parsed, range-checked, recorded, and unknown or inapplicable keys refused.
#include <gtest/gtest.h>

#include "backend_options.hpp"

namespace {
using sm::BackendOptionReader;

TEST(BackendOptions, DefaultsGivenValuesAndRecording) {
  BackendOptionReader r("demo", {{"a", "2.5"}, {"n", "7"}, {"mode", "fast"}, {"a", "3"}});
  EXPECT_EQ(r.number("a", 1, 0, 10), 3);  // the later duplicate wins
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
}  // namespace
