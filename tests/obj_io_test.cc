#include "obj_io.h"

#include <gtest/gtest.h>

#include <fstream>

#include "test_data.h"

namespace facesculpt {
namespace {

class ObjIoTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::fresh_temp_dir("obj"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path write(const std::string& name, const std::string& text) {
    auto p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  std::filesystem::path dir_;
};

TEST_F(ObjIoTest, RoundTripKeepsPositionsAndFaces) {
  Mesh m;
  m.V = {{0, 0, 0}, {10.123456, -2.5, 3}, {1, 1, 1}, {-7.25, 0.00004, 2}};
  m.F = {{0, 1, 2}, {0, 2, 3, 1}};
  auto r = read_obj(write("a.obj", obj_text(m, "header line")));
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->V.size(), m.V.size());
  for (size_t i = 0; i < m.V.size(); ++i) EXPECT_LT((r->V[i] - m.V[i]).norm(), 1e-4);
  EXPECT_EQ(r->F, m.F);
  // Writing what was read gives the same bytes: the format is stable.
  EXPECT_EQ(obj_text(*r, "header line"), obj_text(m, "header line"));
}

TEST_F(ObjIoTest, ReadsTextureIndicesNegativeIndicesAndGroups) {
  auto p = write("b.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\ng skip\nf 1 2 3\ng body\nf 1/5 2/6 -1/7\n");
  auto all = read_obj(p);
  ASSERT_TRUE(all.ok()) << all.error();
  EXPECT_EQ(all->F.size(), 2u);
  auto body = read_obj(p, {.only_group = "body"});
  ASSERT_TRUE(body.ok());
  ASSERT_EQ(body->F.size(), 1u);
  EXPECT_EQ(body->F[0], (std::vector<int>{0, 1, 3}));
}

TEST_F(ObjIoTest, MalformedVertexNamesFileAndLine) {
  auto r = read_obj(write("bad.obj", "v 0 0 0\nv 1 oops 0\nf 1 2 1\n"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("bad.obj:2"), std::string::npos) << r.error();
}

TEST_F(ObjIoTest, TruncatedFileIsAnError) {
  auto r = read_obj(write("cut.obj", "v 0 0 0\nv 1 0 0\nv 0 1"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("cut.obj:3"), std::string::npos) << r.error();
}

TEST_F(ObjIoTest, FaceIndexOutOfRangeAndNanAreErrors) {
  auto r = read_obj(write("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("out of range"), std::string::npos) << r.error();
  auto n = read_obj(write("nan.obj", "v 0 nan 0\n"));
  EXPECT_FALSE(n.ok());
  auto missing = read_obj(dir_ / "does-not-exist.obj");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("cannot open"), std::string::npos);
}

}  // namespace
}  // namespace facesculpt
