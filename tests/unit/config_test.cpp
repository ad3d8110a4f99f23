// Config loading: file:line:col errors, unknown-field rejection with suggestions, --set overrides.
#include <gtest/gtest.h>

#include <algorithm>

#include "quicksand/config.hpp"
#include "quicksand/config/v1/scene.pb.h"
#include "quicksand/dem/v1/dem.pb.h"
#include "quicksand/error.hpp"
#include "scene.hpp"

namespace qs {
namespace {

namespace cfg = ::quicksand::config::v1;

ConfigError parse_error(const std::string& text) {
  cfg::Scene s;
  try {
    parse_textproto(text, "scene.textproto", &s);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for: " << text;
  return ConfigError("", "");
}

TEST(ConfigUnit, UnknownFieldGivesLineColumnAndSuggestion) {
  const auto e = parse_error("name: \"x\"\ntime {\n  windw_s: 0.1\n}\n");
  EXPECT_EQ(e.where(), "scene.textproto:3:3");
  EXPECT_NE(e.what_part().find("unknown field 'windw_s'"), std::string::npos);
  EXPECT_EQ(e.fix(), "did you mean 'window_s'?");
  EXPECT_EQ(e.code(), ExitCode::usage);
}

TEST(ConfigUnit, BadEnumValuePointsAtTheValueAndSuggests) {
  const auto e = parse_error("coupling {\n  scheme: SERIAL_IMPLICT\n}\n");
  EXPECT_EQ(e.where(), "scene.textproto:2:11");
  EXPECT_EQ(e.fix(), "did you mean 'SERIAL_IMPLICIT'?");
}

TEST(ConfigUnit, LocationsCountTabsAndSkipLaterMentions) {
  // Two tabs before the name (the parser counts them as 16 columns) and the name again in a comment.
  const auto e = parse_error("time {\n\t\twindw_s: 1 }   # windw_s is a typo\n");
  EXPECT_EQ(e.where(), "scene.textproto:2:3");
}

TEST(ConfigUnit, SyntaxErrorHasAPosition) {
  const auto e = parse_error("time { t_end_s: }\n");
  EXPECT_EQ(e.where().rfind("scene.textproto:1:", 0), 0u) << e.where();
}

TEST(ConfigUnit, NoSuggestionForAFarWord) {
  const auto e = parse_error("zzzzzzzzzz: 1\n");
  EXPECT_EQ(e.fix().rfind("valid fields here:", 0), 0u) << e.fix();
}

TEST(ConfigUnit, SourceMapLocatesNestedFields) {
  cfg::Scene s;
  SourceMap map;
  parse_textproto("name: \"x\"\ntime {\n  t_end_s: 1\n  window_s: 0.1\n}\n", "f", &s, &map);
  EXPECT_EQ(map.where("time.window_s"), "f:4:3");
  EXPECT_EQ(map.where("time.dem_substeps"), "f:2:1");  // nearest set ancestor
}

TEST(ConfigUnit, OverrideSetsNestedScalarsEnumsAndBools) {
  cfg::Scene s;
  apply_override(&s, "time.window_s=2.5e-3");
  apply_override(&s, "coupling.scheme=SERIAL_IMPLICIT");
  apply_override(&s, "coupling.implicit.continue_unconverged=true");
  apply_override(&s, "coupling.implicit.anderson.depth=7");
  apply_override(&s, "dem.launch.args[0]=--verbose");
  EXPECT_DOUBLE_EQ(s.time().window_s(), 2.5e-3);
  EXPECT_EQ(s.coupling().scheme(), cfg::SERIAL_IMPLICIT);
  EXPECT_TRUE(s.coupling().implicit().continue_unconverged());
  EXPECT_EQ(s.coupling().implicit().anderson().depth(), 7u);
  ASSERT_EQ(s.dem().launch().args_size(), 1);
  EXPECT_EQ(s.dem().launch().args(0), "--verbose");
}

TEST(ConfigUnit, OverrideOfOneofMemberSwitchesTheChoice) {
  cfg::Scene s;
  apply_override(&s, "coupling.implicit.aitken.initial_omega=0.3");
  apply_override(&s, "coupling.implicit.constant.omega=1");
  EXPECT_EQ(s.coupling().implicit().acceleration_case(), cfg::Implicit::kConstant);
}

TEST(ConfigUnit, OverrideSelectsAnEmptySectionWithBraces) {
  // rolling { none {} } has no field to set: `section={}` makes it present, switching the oneof.
  // (In dem_node's settings, where --set dem.contact... arrives without its "dem.".)
  ::quicksand::dem::v1::DemSettings s;
  apply_override(&s, "contact.rolling.elastic_plastic.stiffness_factor=2", nullptr, "dem.");
  apply_override(&s, "contact.rolling.none={}", nullptr, "dem.");
  EXPECT_EQ(s.contact().rolling().model_case(), ::quicksand::dem::v1::RollingModel::kNone);
}

TEST(ConfigUnit, ANodeOverrideErrorNamesTheUsersPath) {
  ::quicksand::dem::v1::DemSettings s;
  try {
    apply_override(&s, "contact.rolling.stifness=2", nullptr, "dem.");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where(), "--set dem.contact.rolling.stifness=2");
  }
}

// The scene cut along its role sections: each text keeps the file's line breaks, so a parser's
// line:col in either is the line:col in the file; launch stays the coordinator's.
TEST(ConfigUnit, SplitSectionsKeepsLinesAndGivesLaunchToTheCoordinator) {
  const std::string text =
      "time { t_end_s: 1 }\ndem {\n  launch { program: \"x\" }\n  gravity { }\n}\ncfd { grid { nx: 2 } }\n";
  const SceneSections parts = split_sections(text, "s.textproto", {"dem", "cfd"});
  ASSERT_EQ(parts.settings.count("dem"), 1u);
  const std::string& dem = parts.settings.at("dem");
  EXPECT_EQ(dem.size(), text.size());
  EXPECT_EQ(std::count(dem.begin(), dem.end(), '\n'), std::count(text.begin(), text.end(), '\n'));
  EXPECT_EQ(dem.find("launch"), std::string::npos);
  EXPECT_EQ(dem.find("gravity"), text.find("gravity"));
  EXPECT_EQ(dem.find("nx"), std::string::npos);
  EXPECT_EQ(parts.settings.at("cfd").find("nx"), text.find("nx"));
  EXPECT_NE(parts.coordinator_text.find("launch"), std::string::npos);
  EXPECT_EQ(parts.coordinator_text.find("gravity"), std::string::npos);
  EXPECT_EQ(parts.coordinator_text.find("nx"), std::string::npos);
  // The coordinator's part parses alone, in its own schema.
  cfg::Scene s;
  EXPECT_NO_THROW(parse_textproto(parts.coordinator_text, "s.textproto", &s));
  EXPECT_EQ(s.dem().launch().program(), "x");
}

ConfigError override_error(const std::string& assignment) {
  cfg::Scene s;
  try {
    apply_override(&s, assignment);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for " << assignment;
  return ConfigError("", "");
}

TEST(ConfigUnit, OverrideErrorsNameTheOverrideAndSuggest) {
  auto e = override_error("coupling.shceme=SERIAL_IMPLICIT");
  EXPECT_EQ(e.where(), "--set coupling.shceme=SERIAL_IMPLICIT");
  EXPECT_EQ(e.fix(), "did you mean 'scheme'?");
  e = override_error("coupling.scheme=IMPLICIT_SERIAL");
  EXPECT_NE(e.what_part().find("not a valid value"), std::string::npos);
  e = override_error("time.window_s=fast");
  EXPECT_NE(e.what_part().find("not a valid number"), std::string::npos);
  e = override_error("time.dem_substeps=-3");
  EXPECT_NE(e.what_part().find("not a valid"), std::string::npos);
  e = override_error("time=3");
  EXPECT_NE(e.what_part().find("is a section"), std::string::npos);
  e = override_error("time.window_s.x=3");
  EXPECT_NE(e.what_part().find("is a value"), std::string::npos);
  e = override_error("novalue");
  EXPECT_NE(e.what_part().find("no '='"), std::string::npos);
  e = override_error("dem.launch.args[3]=x");
  EXPECT_NE(e.what_part().find("past the end"), std::string::npos);
}

TEST(ConfigUnit, OverrideReadsLikeTheTextFormat) {
  cfg::Scene s;
  apply_override(&s, "time.dem_substeps=010");  // decimal, not octal
  EXPECT_EQ(s.time().dem_substeps(), 10u);
  apply_override(&s, "coupling.scheme=3");  // an enum by number
  EXPECT_EQ(s.coupling().scheme(), cfg::SERIAL_IMPLICIT);
  apply_override(&s, "coupling.implicit.continue_unconverged=t");
  EXPECT_TRUE(s.coupling().implicit().continue_unconverged());
  EXPECT_THROW(apply_override(&s, "coupling.scheme=99"), ConfigError);
}

TEST(SceneUnit, ASectionCreatedByAnOverrideIsBlamedOnIt) {
  const std::string text = "time { t_end_s: 1 window_s: 0.1 }\ndem { launch { program: \"x\" } }\n";
  try {
    coord::resolve_scene_text(text, "s.textproto", {"coupling.implicit.max_iterations=5"});
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.where(), "--set coupling.implicit.max_iterations=5");
  }
}

TEST(ConfigUnit, NearestFindsCloseWordsOnly) {
  EXPECT_EQ(nearest("windw", {"window", "time", "name"}), "window");
  EXPECT_EQ(nearest("SCHEME", {"scheme"}), "scheme");
  EXPECT_EQ(nearest("qqqqqqq", {"window", "time"}), "");
}

// Scene rules (coordinator/src/scene.cpp).
// The coordinator's checks: those of its own part, then (complete_scene) those that need the
// nodes' reports; here with no reports (the window is set).
coord::ResolvedScene resolved(const std::string& text, const std::vector<std::string>& overrides = {}) {
  coord::ResolvedScene s = coord::resolve_scene_text(text, "s.textproto", overrides);
  coord::complete_scene(s, {});
  return s;
}
ConfigError scene_error(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    resolved(text, overrides);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for: " << text;
  return ConfigError("", "");
}

const std::string kGood =
    "name: \"t\"\ntime {\n  t_end_s: 1\n  window_s: 0.1\n}\ndem { launch { program: \"x\" } }\n"
    "cfd { launch { program: \"x\" } }\n";

TEST(SceneUnit, AGoodSceneResolves) {
  const auto s = resolved(kGood);
  EXPECT_EQ(s.windows, 10u);
  EXPECT_EQ(s.dem_substeps, 100u);
  EXPECT_EQ(s.scheme, coord::cfg::SERIAL_EXPLICIT);
  EXPECT_EQ(s.hash.rfind("fnv1a64:", 0), 0u);
}

TEST(SceneUnit, StepsThatDoNotFitAreRefused) {
  auto e = scene_error(kGood, {"time.window_s=0.3"});
  EXPECT_NE(e.rule().find("whole number of coupling windows"), std::string::npos);
  e = scene_error(kGood, {"time.dem_dt_s=0.003"});
  EXPECT_NE(e.rule().find("exactly dem_substeps"), std::string::npos);
  EXPECT_EQ(e.where(), "--set time.dem_dt_s=0.003");
  // A DEM step that fits is accepted.
  EXPECT_NO_THROW(resolved(kGood, {"time.dem_dt_s=0.001"}));
}

TEST(SceneUnit, InconsistentCouplingIsRefusedWithItsLocation) {
  auto e = scene_error(kGood + "coupling {\n  waveform: LINEAR\n}\n");
  EXPECT_EQ(e.where(), "s.textproto:9:3");
  e = scene_error(kGood, {"coupling.scheme=SERIAL_IMPLICIT"});
  EXPECT_NE(e.what_part().find("no convergence measure"), std::string::npos);
  e = scene_error(kGood, {"coupling.implicit.rel_tolerance=1e-6"});
  EXPECT_NE(e.rule().find("SERIAL_IMPLICIT only"), std::string::npos);
  e = scene_error(kGood, {"coupling.scheme=SERIAL_IMPLICIT", "coupling.implicit.rel_tolerance=1e-6",
                          "coupling.implicit.min_iterations=9", "coupling.implicit.max_iterations=3"});
  EXPECT_NE(e.rule().find("min_iterations <= max_iterations"), std::string::npos);
}

// A node override for a role the scene does not have would be dropped: refused instead.
TEST(SceneUnit, AnOverrideForAMissingNodeIsRefused) {
  const std::string dry = "name: \"t\"\ntime {\n  t_end_s: 1\n  window_s: 0.1\n}\ndem { launch { program: \"x\" } }\n";
  const auto e = scene_error(dry, {"cfd.grid.nx=3"});
  EXPECT_EQ(e.where(), "--set cfd.grid.nx=3");
  EXPECT_NE(e.what_part().find("no cfd node"), std::string::npos);
}

TEST(SceneUnit, MissingSectionsAreRefused) {
  // The nodes come first (the time section is checked with their reports).
  EXPECT_NE(scene_error("name: \"t\"\ndem { launch { program: \"x\" } }\n").what_part().find("no time section"),
            std::string::npos);
  EXPECT_NE(scene_error("time { t_end_s: 1 window_s: 0.5 }\n").what_part().find("no dem section"),
            std::string::npos);
}

}  // namespace
}  // namespace qs
