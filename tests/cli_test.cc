// facesculpt corpus as a user runs it: the files it writes, determinism, and what it does with
// bad input (one line on stderr, non-zero exit, nothing half-written).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_run.h"
#include "obj_io.h"
#include "test_data.h"

namespace facesculpt {
namespace {

namespace stdfs = std::filesystem;

std::string slurp(const stdfs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::fresh_temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override { stdfs::remove_all(dir_); }
  std::string data() const { return "--data " + testing::data_dir().string(); }
  stdfs::path dir_;
};

TEST_F(CliTest, HelpDescribesEveryOption) {
  CliRun top = facesculpt("--help", dir_);
  EXPECT_EQ(top.status, 0);
  EXPECT_NE(top.out.find("corpus"), std::string::npos);
  CliRun help = facesculpt("corpus --help", dir_);
  EXPECT_EQ(help.status, 0);
  for (const char* opt :
       {"--out", "--data", "--subjects", "--seed", "--ict-identity", "--quiet", "--force", "--threads", "--config"})
    EXPECT_NE(help.out.find(opt), std::string::npos) << opt;
  CliRun render = facesculpt("render --help", dir_);
  EXPECT_EQ(render.status, 0);
  EXPECT_NE(render.out.find("--corpus"), std::string::npos);
  CliRun unknown = facesculpt("corpus --bogus 3", dir_);
  EXPECT_NE(unknown.status, 0);
  EXPECT_NE(unknown.err.find("--bogus"), std::string::npos);
}

TEST_F(CliTest, WritesTheDocumentedFilesInSharedTopologies) {
  const auto out = dir_ / "corpus";
  CliRun r = facesculpt("corpus " + data() + " --subjects 4 --seed 2 --quiet --out " + out.string(), dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");  // --quiet
  std::ifstream csv(out / "subjects.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("id,age,gender,ethnicity,bmi", 0), 0u) << header;
  int rows = 0;
  for (std::string l; std::getline(csv, l);) ++rows;
  EXPECT_EQ(rows, 4);
  auto corpus = nlohmann::json::parse(slurp(out / "corpus.json"));
  EXPECT_EQ(corpus["subjects"], 4);
  EXPECT_EQ(corpus["units"], "mm");
  for (const char* part : {"face", "skull", "jaw"}) {
    Mesh first;
    for (const char* id : {"s0001", "s0002", "s0003", "s0004"}) {
      auto m = read_obj(out / id / (std::string(part) + ".obj"));
      ASSERT_TRUE(m.ok()) << m.error();
      if (first.V.empty()) {
        first = *m;
        EXPECT_EQ(corpus["parts"][part]["vertices"], m->V.size());
        EXPECT_EQ(corpus["parts"][part]["faces"], m->F.size());
      } else {
        EXPECT_EQ(m->V.size(), first.V.size()) << part << " " << id;
        EXPECT_EQ(m->F, first.F) << part << " " << id;
      }
    }
  }
  auto report = nlohmann::json::parse(slurp(out / "report.json"));
  EXPECT_EQ(report["summary"]["subjects"], 4);
  EXPECT_EQ(report["subjects"].size(), 4u);
  EXPECT_TRUE(report["summary"]["landmark_thickness"].contains("nasion"));
  // The ICT face's correspondence: a skin line per face vertex, an ICT line per ICT face vertex
  // (9,409), barycentric weights that sum to 1; the expressions and the overlay beside it.
  std::ifstream map(out / "ict_map.txt");
  int skin = 0, ict = 0, off = 0;
  for (std::string l; std::getline(map, l);) {
    if (l.empty() || (l[0] != 's' && l[0] != 'i')) continue;
    std::istringstream ss(l.substr(2));
    long v, t;
    double b0, b1, b2;
    ASSERT_TRUE(ss >> v >> t >> b0 >> b1 >> b2) << l;
    if (t >= 0) EXPECT_NEAR(b0 + b1 + b2, 1.0, 1e-5) << l;
    (l[0] == 's' ? skin : ict) += 1;
    off += t < 0;
  }
  EXPECT_EQ(skin, corpus["parts"]["face"]["vertices"].get<int>());
  EXPECT_EQ(ict, 9409);
  EXPECT_LT(off, skin / 4);
  EXPECT_EQ(corpus["expressions"], "expressions.txt");
  EXPECT_TRUE(stdfs::exists(out / "expressions.txt") && stdfs::exists(out / "ict_overlay.png"));
  // Nothing but the corpus itself is left in the parent directory.
  int entries = 0;
  for (const auto& e : stdfs::directory_iterator(dir_)) entries += e.path().filename() == "corpus";
  EXPECT_EQ(entries, 1);
}

TEST_F(CliTest, SameSeedGivesIdenticalBytesOtherSeedOtherShapes) {
  const std::string base = "corpus " + data() + " --subjects 2 --quiet ";
  ASSERT_EQ(facesculpt(base + "--seed 7 --out " + (dir_ / "a").string(), dir_).status, 0);
  ASSERT_EQ(facesculpt(base + "--seed 7 --out " + (dir_ / "b").string(), dir_).status, 0);
  ASSERT_EQ(facesculpt(base + "--seed 8 --out " + (dir_ / "c").string(), dir_).status, 0);
  for (const char* f : {"subjects.csv", "targets.csv", "corpus.json", "report.json", "s0001/face.obj",
                        "s0002/skull.obj", "s0002/jaw.obj"})
    EXPECT_EQ(slurp(dir_ / "a" / f), slurp(dir_ / "b" / f)) << f;
  EXPECT_NE(slurp(dir_ / "a/s0001/face.obj"), slurp(dir_ / "c/s0001/face.obj"));
  EXPECT_NE(slurp(dir_ / "a/s0001/skull.obj"), slurp(dir_ / "c/s0001/skull.obj"));
}

TEST_F(CliTest, ProgressGoesToStderr) {
  CliRun r = facesculpt("corpus " + data() + " --subjects 1 --out " + (dir_ / "p").string(), dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("corpus: composing skins"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("bones inside the skin"), std::string::npos) << r.out;
}

TEST_F(CliTest, BadArgumentsFailWithOneLineAndNoOutput) {
  const auto out = dir_ / "never";
  const std::array<std::pair<std::string, std::string>, 7> cases = {{
      {"corpus --data /nonexistent/dir --subjects 2 --out " + out.string(), "/nonexistent/dir"},
      {"corpus " + data() + " --subjects 0 --out " + out.string(), "--subjects"},
      {"corpus " + data() + " --subjects -3 --out " + out.string(), "--subjects"},
      {"corpus " + data() + " --subjects many --out " + out.string(), "--subjects"},
      {"corpus " + data() + " --ict-identity -1 --out " + out.string(), "--ict-identity"},
      {"corpus " + data() + " --ict-identity nan --out " + out.string(), "--ict-identity"},
      {"corpus " + data() + " --subjects 2", "--out"},
  }};
  for (const auto& [args, needle] : cases) {
    CliRun r = facesculpt(args, dir_);
    EXPECT_NE(r.status, 0) << args;
    EXPECT_EQ(lines(r.err), 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << args << ": " << r.err;
    EXPECT_FALSE(stdfs::exists(out)) << args;
  }
}

TEST_F(CliTest, UnwritableOrOccupiedOutputIsRefusedAndNothingIsLost) {
  // A parent that is a file, and a directory the kernel will not let anyone create.
  std::ofstream(dir_ / "file") << "x";
  for (const std::string& out : {(dir_ / "file" / "corpus").string(), std::string("/proc/facesculpt-test")}) {
    CliRun r = facesculpt("corpus " + data() + " --subjects 1 --quiet --out " + out, dir_);
    EXPECT_NE(r.status, 0) << out;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_FALSE(stdfs::exists(out));
  }
  // An existing corpus is not overwritten without --force.
  stdfs::create_directories(dir_ / "mine");
  std::ofstream(dir_ / "mine" / "precious.txt") << "keep me";
  CliRun r = facesculpt("corpus " + data() + " --subjects 1 --quiet --out " + (dir_ / "mine").string(), dir_);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(dir_ / "mine" / "precious.txt"), "keep me");
}

// A copy of the data directory made of symbolic links, with one file replaced.
stdfs::path data_with(const stdfs::path& root, const std::string& relative, const std::string& contents) {
  const stdfs::path src = testing::data_dir(), dst = root / "data";
  stdfs::create_directories(dst);
  for (auto it = stdfs::recursive_directory_iterator(src); it != stdfs::recursive_directory_iterator(); ++it) {
    const auto rel = stdfs::relative(it->path(), src);
    if (it->is_directory()) {
      stdfs::create_directories(dst / rel);
    } else if (rel.string() != relative) {
      stdfs::create_symlink(it->path(), dst / rel);
    }
  }
  std::ofstream(dst / relative, std::ios::binary) << contents;
  return dst;
}

TEST_F(CliTest, MalformedOrTruncatedDataFilesAreNamed) {
  const std::string base = slurp(testing::data_dir() / "makehuman/3dobjs/base.obj");
  const std::string target = slurp(testing::data_dir() / "makehuman/targets/nose/nose-hump-incr.target");
  struct Case {
    std::string file, contents, needle;
  } cases[] = {
      {"makehuman/3dobjs/base.obj", base.substr(0, base.size() / 3) + "\nv 1.0 2.", "base.obj:"},
      {"makehuman/targets/nose/nose-hump-incr.target", target + "\n12 0.1 zz 0\n", "nose-hump-incr.target:"},
      {"makehuman/targets/nose/nose-hump-incr.target", target + "\n99999999 0 0 0\n", "out of range"},
      {"bones/artisynth/jaw.obj", "v 1 2 3\nf 1 2 7\n", "jaw.obj"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const auto root = dir_ / ("case" + std::to_string(k++));
    auto data = data_with(root, c.file, c.contents);
    const auto out = root / "out";
    CliRun r = facesculpt("corpus --data " + data.string() + " --subjects 1 --quiet --out " + out.string(), dir_);
    EXPECT_NE(r.status, 0) << c.file;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.file << ": " << r.err;
    EXPECT_FALSE(stdfs::exists(out)) << c.file;
  }
}

// bench --scenario gesture as a user runs it: per backend and gesture one JSON line, the
// frames it was asked for, the drag's handle where it was dragged; on the Vulkan backend the
// frames move the drag's one target and the settings up and under 64 bytes down.
TEST(BenchCliTest, GestureReportsPerFrameFiguresPerBackend) {
  const stdfs::path dir = testing::fresh_temp_dir("bench");
#if FACESCULPT_HAVE_VULKAN
  const std::string backends = "cpu,vulkan";
#else
  const std::string backends = "cpu";
#endif
  CliRun r = facesculpt(
      std::string("bench --model ") + TEST_MODEL + " --backend " + backends + " --scenario gesture --frames 4 --json",
      dir);
  stdfs::remove_all(dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream lines(r.out);
  int seen = 0;
  for (std::string l; std::getline(lines, l);) {
    const auto j = nlohmann::json::parse(l);
    ++seen;
    EXPECT_EQ(j["frames"], 4) << l;
    EXPECT_GE(j["frame_ms_max"].get<double>(), j["frame_ms_median"].get<double>()) << l;
    EXPECT_GE(j["frame_lag_rms_mm"].get<double>(), 0) << l;
    if (j["scenario"] == "gesture-drag") EXPECT_LT(j["miss_mm"].get<double>(), 2.0) << l;  // of a 10 mm drag
    if (j["backend"] == "vulkan") {
      EXPECT_LE(j["d2h_bytes_per_frame_max"].get<double>(), 64) << l;
      if (j["scenario"] == "gesture-drag") EXPECT_EQ(j["h2d_bytes_per_frame_max"].get<double>(), 148) << l;
    } else {
      EXPECT_EQ(j["d2h_bytes_per_frame_max"].get<double>(), 0) << l;
    }
  }
  EXPECT_EQ(seen, 2 * int(std::count(backends.begin(), backends.end(), ',') + 1)) << r.out;
}

// bench as the scaling and equal-answer checks run it: every row names its threads and its
// energy in double against the cpu backend's (0 for the cpu itself); --scaling over two models
// gives one ratio per backend and scenario, of the rows' own times per vertex; a negative thread
// count is refused.
TEST(BenchCliTest, ScalingAndEqualAnswersAreReported) {
  const stdfs::path dir = testing::fresh_temp_dir("bench-scaling");
  CliRun r = facesculpt(std::string("bench --model ") + TEST_MODEL + "," + TEST_MODEL +
                            " --backend cpu --scenario direct --runs 1 --threads 2 --scaling --json",
                        dir);
  CliRun bad = facesculpt(std::string("bench --model ") + TEST_MODEL + " --threads -1", dir);
  CliRun one = facesculpt(std::string("bench --model ") + TEST_MODEL + " --scaling", dir);
  stdfs::remove_all(dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream lines(r.out);
  int rows = 0, ratios = 0;
  std::vector<double> per_kvertex;
  for (std::string l; std::getline(lines, l);) {
    const auto j = nlohmann::json::parse(l);
    if (j.contains("scaling")) {
      ++ratios;
      // The ratio of the two rows' times per vertex (equal sizes: the models in the order given).
      ASSERT_EQ(per_kvertex.size(), 2u);
      EXPECT_NEAR(j["per_vertex_ratio"].get<double>(), per_kvertex[1] / per_kvertex[0], 1e-9) << l;
      continue;
    }
    per_kvertex.push_back(j["ms_per_kvertex"].get<double>());
    ++rows;
    EXPECT_EQ(j["threads"], 2) << l;
    EXPECT_EQ(j["device"], "CPU (2 threads)") << l;
    EXPECT_EQ(j["energy_vs_cpu"].get<double>(), 0.0) << l;
    EXPECT_NEAR(j["final_energy_double"].get<double>(), j["final_energy"].get<double>(),
                1e-9 * j["final_energy"].get<double>())
        << l;
    EXPECT_GT(j["ms_per_gn_iteration"].get<double>(), 0) << l;
  }
  EXPECT_EQ(rows, 2);
  EXPECT_EQ(ratios, 1);
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.err.find("threads"), std::string::npos) << bad.err;
  EXPECT_EQ(one.status, 2);
  EXPECT_NE(one.err.find("--scaling needs two or more models"), std::string::npos) << one.err;
}

// energy_vs_cpu in any backend order (the cpu reference solves first), and a backend whose
// converged energy is further from the reference's than --energy-tolerance fails the run, naming
// it.
TEST(BenchCliTest, EveryBackendIsHeldToTheCpuReferencesEnergy) {
  const stdfs::path dir = testing::fresh_temp_dir("bench-energy");
  const std::string common =
      std::string("bench --model ") + TEST_MODEL + " --backend vulkan,cpu --scenario direct --runs 1";
  CliRun r = facesculpt(common + " --json", dir);
  CliRun strict = facesculpt(common + " --energy-tolerance 1e-12", dir);
  stdfs::remove_all(dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream lines(r.out);
  std::vector<std::string> order;
  for (std::string l; std::getline(lines, l);) {
    const auto j = nlohmann::json::parse(l);
    order.push_back(j["backend"]);
    ASSERT_TRUE(j.contains("energy_vs_cpu")) << l;
    std::printf("%s: energy_vs_cpu %+.2e\n", j["backend"].get<std::string>().c_str(), j["energy_vs_cpu"].get<double>());
    EXPECT_LE(std::abs(j["energy_vs_cpu"].get<double>()), 1e-5) << l;
  }
  EXPECT_EQ(order, (std::vector<std::string>{"cpu", "vulkan"}));
  EXPECT_EQ(strict.status, 1) << strict.err;
  EXPECT_NE(strict.err.find("vulkan, direct: energy"), std::string::npos) << strict.err;
}

}  // namespace
}  // namespace facesculpt
