// Saves that survive a kill (docs/reliability.md#saves-that-survive-a-kill): a child process
// writes sessions, models and GLBs to fixed paths over and over, and the parent SIGKILLs it at
// random points, about half of them while a temporary is open (docs/design.md#formats: every
// file is written to a temporary beside it and renamed into place). After each kill:
//   - the file is, byte for byte, the version the child last reported complete or the one it
//     was writing (the rename happened, the report did not), never a torn one, and it loads
//     (read_session, load_model, a GLB whose header and chunk lengths agree and that tinygltf
//     reads);
//   - temporaries do not pile up: a killed writer leaves at most its own, and the next write
//     removes it; after the last write none is left.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <tiny_gltf.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <thread>

#include "atomic_output.h"
#include "editor/face_export.h"
#include "editor/session.h"
#include "model/model_io.h"
#include "test_data.h"

namespace facesculpt {
namespace {

namespace fs = std::filesystem;

// A GLB whose 12-byte header (magic "glTF", version 2, total length) and chunk headers (length,
// type) add up to the file's size, with a JSON chunk first; "" if so, else what is wrong.
std::string glb_problem(const std::string& b) {
  auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, b.data() + at, 4);
    return v;
  };
  if (b.size() < 20) return "shorter than a GLB header (" + std::to_string(b.size()) + " bytes)";
  if (u32(0) != 0x46546C67u || u32(4) != 2) return "not a version-2 GLB";
  if (u32(8) != b.size()) return "header length " + std::to_string(u32(8)) + ", file " + std::to_string(b.size());
  size_t at = 12;
  int chunks = 0;
  while (at < b.size()) {
    if (at + 8 > b.size()) return "a chunk header is cut off";
    const uint32_t len = u32(at), type = u32(at + 4);
    if (chunks == 0 && type != 0x4E4F534Au) return "the first chunk is not JSON";
    if (at + 8 + uint64_t(len) > b.size()) return "a chunk runs past the end";
    at += 8 + len;
    ++chunks;
  }
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  if (!loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(b.data()),
                                   static_cast<unsigned>(b.size())))
    return "tinygltf: " + err;
  if (m.meshes.size() != 3) return "not the face, skull and jaw";
  return "";
}

// What one kind of file is: its complete versions (bytes), how the child writes version i, and
// whether a file loads ("" if it does).
struct Kind {
  std::string name;
  fs::path path;
  std::vector<std::string> versions;
  std::function<Status(int)> write;
  std::function<std::string()> load_problem;
};

// The temporaries beside `path` (write_file_atomic's `NAME.tmp-PID`), by pid.
std::vector<long> temporaries(const fs::path& path) {
  std::vector<long> pids;
  const std::string prefix = path.filename().string() + ".tmp-";
  for (const auto& e : fs::directory_iterator(path.parent_path())) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0) pids.push_back(std::stol(n.substr(prefix.size())));
  }
  return pids;
}

struct KindFigures {
  int kills = 0, mid_write = 0, survived = 0, most_temporaries = 0;
  long writes = 0;  // completed by the children
};

class AtomicKillTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = load_model(TEST_MODEL);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
    id_ = new std::string(model_identity(TEST_MODEL));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete id_;
  }
  void SetUp() override { dir_ = testing::fresh_temp_dir("kill"); }
  void TearDown() override { fs::remove_all(dir_); }

  // Three versions of each kind, different in their bytes.
  Kind session_kind() {
    Kind k{"session", dir_ / "edit.session", {}, nullptr, nullptr};
    std::vector<Session> s(3);
    for (int v = 0; v < 3; ++v) {
      s[v].model = *id_;
      s[v].seed = uint64_t(v + 1);
      s[v].backend = "cpu";
      s[v].face = "0123456789abcdef";
      // A long sculpting session: 400 ops (about 100 KB).
      for (int i = 0; i < 400; ++i) {
        ops::Drag d;
        d.point.landmark = i % 2 ? "nose_tip" : "pogonion";
        d.by = Vec3(0.01 * i, v, 1);
        if (i % 5 == 4) s[v].ops.push_back(ops::Semantic{"age", 0.1 * i + v, std::nullopt});
        else s[v].ops.push_back(d);
      }
    }
    k.write = [s, p = k.path](int v) { return write_session(p.string(), s[v]); };
    k.load_problem = [p = k.path] {
      auto r = read_session(p.string(), *model_, *id_);
      return r.ok() ? std::string() : r.error();
    };
    return k;
  }
  Kind model_kind() {
    Kind k{"model", dir_ / "face.fsm", {}, nullptr, nullptr};
    auto models = std::make_shared<std::vector<Model>>(3, *model_);
    for (int v = 0; v < 3; ++v) (*models)[v].seed = 1000 + v;  // a field of META: other bytes, same size
    k.write = [models, p = k.path](int v) { return save_model((*models)[v], p); };
    k.load_problem = [p = k.path] {
      auto r = load_model(p);
      return r.ok() ? std::string() : r.error();
    };
    return k;
  }
  Kind glb_kind() {
    Kind k{"glb", dir_ / "head.glb", {}, nullptr, nullptr};
    auto heads = std::make_shared<std::vector<ExportedHead>>(3);
    const BoneState bones = rest_bones(*model_);
    for (int v = 0; v < 3; ++v) {
      ExportedHead& h = (*heads)[v];
      h.face = model_->mean_face;
      for (Vec3& x : h.face) x.z() += v;
      h.faces = model_->faces;
      h.bones = bones;
      h.skull = &model_->skull;
      h.jaw = &model_->jaw;
    }
    k.write = [heads, p = k.path](int v) { return export_head(p, (*heads)[v]); };
    k.load_problem = [p = k.path] { return glb_problem(testing::slurp_file(p)); };
    return k;
  }

  // Kills `kills` writers of `k` at random points; returns the figures (and fails the test on
  // any torn file or piled-up temporaries).
  KindFigures kill_writers(Kind& k, int kills, uint64_t seed) {
    KindFigures f;
    // The versions' bytes, and how long one write takes here.
    double cycle = 0;
    for (int v = 0; v < 3; ++v) {
      const auto t0 = std::chrono::steady_clock::now();
      const Status st = k.write(v);
      cycle = std::max(cycle, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      EXPECT_TRUE(st.ok()) << st.error();
      k.versions.push_back(testing::slurp_file(k.path));
    }
    EXPECT_NE(k.versions[0], k.versions[1]);
    EXPECT_NE(k.versions[1], k.versions[2]);
    // How long the temporary is open: the bytes alone written through write_file_atomic.
    double window = 0;
    {
      const fs::path scratch = dir_ / "scratch";
      const auto t0 = std::chrono::steady_clock::now();
      EXPECT_TRUE(write_file_atomic(scratch, k.versions[0]).ok());
      window = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      fs::remove(scratch);
    }
    auto spin = [](double seconds) {  // finer than a sleep: the window of a session is ~0.1 ms
      const auto t0 = std::chrono::steady_clock::now();
      while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {}
    };
    bool broken = false;  // a torn file: the rest of this kind's kills would only repeat it
    bool piled = false;   // temporaries left: reported once, the kills go on to count them
    int on_disk = 2;      // the last version written
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    for (int kill = 0; kill < kills && !broken; ++kill) {
      int pipe_fd[2];
      if (::pipe(pipe_fd) != 0) {
        ADD_FAILURE() << "pipe: " << std::strerror(errno);
        break;
      }
      const int first = (on_disk + 1) % 3;
      const pid_t child = ::fork();
      if (child < 0) {
        ADD_FAILURE() << "fork: " << std::strerror(errno);
        break;
      }
      if (child == 0) {  // the writer: versions first, first + 1, ... until it is killed
        ::close(pipe_fd[0]);
        for (int i = 0;; ++i) {
          const int v = (first + i) % 3;
          const char done = k.write(v) ? char('0' + v) : 'E';
          if (::write(pipe_fd[1], &done, 1) != 1 || done == 'E') ::_exit(2);
        }
      }
      ::close(pipe_fd[1]);
      // Half the kills while the child's temporary is open: wait for it to appear, then up to
      // the time its bytes take; the others anywhere in up to two whole writes.
      const fs::path tmp = fs::path(k.path.string() + ".tmp-" + std::to_string(child));
      if (u(rng) < 0.5) {
        const auto t0 = std::chrono::steady_clock::now();
        struct stat sb;
        while (::stat(tmp.c_str(), &sb) != 0 &&
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 5 * cycle + 1) {}
        spin(window * u(rng));
      } else {
        std::this_thread::sleep_for(std::chrono::duration<double>(2 * cycle * u(rng)));
      }
      ::kill(child, SIGKILL);
      int status = 0;
      ::waitpid(child, &status, 0);
      ++f.kills;
      std::string reports;
      char c;
      while (::read(pipe_fd[0], &c, 1) == 1) reports += c;
      ::close(pipe_fd[0]);
      const std::string at = k.name + " kill " + std::to_string(kill) + " (seed " + std::to_string(seed) + ", " +
                             std::to_string(reports.size()) + " writes completed before it)";
      if (!WIFSIGNALED(status) || WTERMSIG(status) != SIGKILL || reports.find('E') != std::string::npos) {
        ADD_FAILURE() << at << ": the writer failed on its own (status " << status << ", reports '" << reports << "')";
        broken = true;
        continue;
      }
      f.writes += long(reports.size());
      // The file: the last version reported, or the next one (renamed, not yet reported).
      const int last = reports.empty() ? on_disk : reports.back() - '0';
      const int next = reports.empty() ? first : (last + 1) % 3;
      const std::string bytes = testing::slurp_file(k.path);
      if (bytes == k.versions[last]) on_disk = last;
      else if (bytes == k.versions[next]) on_disk = next;
      else {
        ADD_FAILURE() << at << ": the file (" << bytes.size() << " bytes) is neither version " << last << " ("
                      << k.versions[last].size() << " bytes) nor version " << next;
        broken = true;
        continue;
      }
      if (const std::string p = k.load_problem(); !p.empty()) {
        ADD_FAILURE() << at << ": the file does not load: " << p;
        broken = true;
        continue;
      }
      ++f.survived;
      // Temporaries: at most the killed writer's own, and none of an earlier writer once this
      // one completed a write (its first write removed them).
      const std::vector<long> left = temporaries(k.path);
      f.most_temporaries = std::max(f.most_temporaries, int(left.size()));
      f.mid_write += std::count(left.begin(), left.end(), long(child)) > 0;
      for (long pid : left)
        if (pid != child && !reports.empty() && !piled) {
          ADD_FAILURE() << at << ": the temporary of an earlier writer (pid " << pid << ") is still there";
          piled = true;
        }
      if (left.size() > 2 && !piled) {
        ADD_FAILURE() << at << ": " << left.size() << " temporaries pile up";
        piled = true;
      }
    }
    // A write after all that succeeds and leaves no temporary.
    const Status st = k.write(0);
    EXPECT_TRUE(st.ok()) << st.error();
    EXPECT_EQ(testing::slurp_file(k.path), k.versions[0]);
    EXPECT_TRUE(temporaries(k.path).empty()) << temporaries(k.path).size() << " temporaries left after the last write";
    std::printf(
        "kill %s (%zu bytes): %d kills (%d with the temporary open), %d left a complete file that loads; "
        "%ld writes completed; at most %d temporaries at once; one write %.1f ms (%.2f ms of it the bytes)\n",
        k.name.c_str(), k.versions[0].size(), f.kills, f.mid_write, f.survived, f.writes, f.most_temporaries,
        1e3 * cycle, 1e3 * window);
    return f;
  }

  static Model* model_;
  static std::string* id_;
  fs::path dir_;
};
Model* AtomicKillTest::model_ = nullptr;
std::string* AtomicKillTest::id_ = nullptr;

TEST_F(AtomicKillTest, SessionsModelsAndGlbsSurviveKilledWriters) {
  Kind session = session_kind(), model = model_kind(), glb = glb_kind();
  // Kills per kind: 30 sessions and GLBs, 20 models (a model write takes a third of a
  // second here); FACESCULPT_KILLS=N for N of each.
  const char* env = std::getenv("FACESCULPT_KILLS");
  const int n = env && *env ? std::max(1, std::atoi(env)) : 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (auto [kind, seed, kills] :
       {std::tuple{&session, 1, n ? n : 30}, std::tuple{&model, 2, n ? n : 20}, std::tuple{&glb, 3, n ? n : 30}}) {
    SCOPED_TRACE(kind->name);
    const KindFigures f = kill_writers(*kind, kills, seed);
    EXPECT_EQ(f.survived, kills);
    // The kills did land inside writes (a test whose kills all fell between writes checks
    // nothing): 7-12 of 20-30 per kind here.
    EXPECT_GE(f.mid_write, 3) << "kills with the temporary open";
  }
  std::printf("kill: %.1f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

// The rule itself: a write removes the temporaries of its destination whose writer is gone,
// and leaves a live process's, another file's and anything not of the form NAME.tmp-PID.
TEST_F(AtomicKillTest, AWriteRemovesTheTemporariesOfDeadWritersOnly) {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);  // a pid that is gone (until it is reused)
  const fs::path f = dir_ / "a.session";
  const std::string dead = f.string() + ".tmp-" + std::to_string(child);
  const std::string live = f.string() + ".tmp-" + std::to_string(::getppid());
  const std::vector<std::string> kept = {live, (dir_ / "b.session.tmp-").string() + std::to_string(child),
                                         f.string() + ".tmp-x1", f.string() + ".tmp-"};
  for (const std::string& p : kept) std::ofstream(p) << "x";
  std::ofstream(dead) << "half a sess";
  ASSERT_TRUE(write_file_atomic(f, "whole").ok());
  EXPECT_FALSE(fs::exists(dead));
  for (const std::string& p : kept) EXPECT_TRUE(fs::exists(p)) << p;
  EXPECT_EQ(testing::slurp_file(f), "whole");
}

}  // namespace
}  // namespace facesculpt
