// `bbw weights SURFACE SKELETON` goes through the character path: adaptations on the
// terminal and in the report; --strict refuses them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bbw/io.hpp"
#include "character/character_fixtures.hpp"
#include "cli_run.hpp"

namespace fs = std::filesystem;

namespace {

TEST(CharacterCli, EndJointOutsideIsClippedReportedAndRefusedWithStrict) {
  const fs::path dir = fs::temp_directory_path() / ("bbw-char-cli-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const bbw::SurfacePart b = bbw::testchar::body();
  bbw::write_obj((dir / "body.obj").string(), b.V, b.F);
  // The head bone ends 0.2 beyond the tip at x = 1.3.
  std::ofstream(dir / "body.tgf") << "1 -1 0 0\n2 0.3 0 0\n3 1.5 0 0\n#\n1 2\n2 3\n#\n";
  const std::string args = "weights " + (dir / "body.obj").string() + " " +
                           (dir / "body.tgf").string() + " -o " + (dir / "W.dmat").string() +
                           " --elements 3000";
  const bbw::test::CliRun r =
      bbw::test::run_bbw(args + " --report " + (dir / "r.json").string(), dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("adapted (joint_clipped): bone 1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("stages: domain"), std::string::npos) << r.err;
  const Eigen::MatrixXd W = bbw::read_dmat((dir / "W.dmat").string());
  EXPECT_EQ(W.rows(), b.V.rows());
  EXPECT_GT(W(0, 1), 0.95);
  std::ifstream f(dir / "r.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["adaptations"].size(), 1u);
  EXPECT_EQ(j["adaptations"][0]["kind"], "joint_clipped");
  EXPECT_GT(j["stages"]["total_s"].get<double>(), 0.0);
  fs::remove(dir / "W.dmat");
  const bbw::test::CliRun s = bbw::test::run_bbw(args + " --strict", dir);
  EXPECT_EQ(s.code, 2) << s.err;
  EXPECT_NE(s.err.find("strict"), std::string::npos) << s.err;
  EXPECT_FALSE(fs::exists(dir / "W.dmat"));
  fs::remove_all(dir);
}

}  // namespace
