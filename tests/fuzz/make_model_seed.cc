// Writes the smallest model the loader accepts (a quad face in one patch, one mode, a one-
// triangle skull and jaw, one semantic direction), as the model fuzzer's seed: the stand-in
// model is ~10 MB, which would leave libFuzzer a few executions a second.
//
//   make_model_seed OUT
#include <cstdio>
#include <fstream>

#include "model/model_io.h"

namespace {

facesculpt::BoneModel bone(const char* name, double z) {
  facesculpt::BoneModel b;
  b.name = name;
  b.mean = {{0, 0, z}, {10, 0, z}, {0, 10, z}};
  b.triangles = {{0, 1, 2}};
  b.modes = Eigen::MatrixXd::Zero(9, 1);
  b.modes(2, 0) = 1;
  b.variance = Eigen::VectorXd::Ones(1);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace facesculpt;
  if (argc != 2) return std::fprintf(stderr, "usage: make_model_seed OUT\n"), 2;
  Model m;
  m.mean_face = {{0, 0, 10}, {10, 0, 10}, {10, 10, 10}, {0, 10, 10}};
  m.faces = {{0, 1, 2, 3}};
  m.normals.assign(4, Vec3(0, 0, 1));
  m.landmarks = {{"nose_tip", 2}};
  m.mirror = {1, 0, 3, 2};
  m.modes = 1;
  Patch p;
  p.vertices = {0, 1, 2, 3};
  p.weight = {1, 1, 1, 1};
  p.centroid = Vec3(5, 5, 10);
  p.mean = Eigen::MatrixXd(4, 3);
  for (int i = 0; i < 4; ++i) p.mean.row(i) = (m.mean_face[i] - p.centroid).transpose();
  p.modes = Eigen::MatrixXd::Zero(12, 1);
  p.modes(2, 0) = 1;
  p.variance = Eigen::VectorXd::Ones(1);
  p.variance_captured = 1;
  m.patches = {p};
  AnatomicalSample a;
  a.vertex = 0, a.patch = 0, a.local = 0, a.bone = 0, a.triangle = 0;
  a.barycentric = Vec3(1, 0, 0);
  a.normal = a.frame = Vec3(0, 0, 1);
  a.thickness = 10;
  a.weight = 0.5;  // written in the AWGT section
  a.d_thickness = Eigen::VectorXd::Zero(1);
  a.d_point = a.d_normal = Eigen::MatrixXd::Zero(3, 1);
  m.samples = {a};
  m.skull = bone("skull", 0);
  m.jaw = bone("jaw", -5);
  SemanticDirection s;
  s.name = "age", s.unit = "year", s.lo = 20, s.hi = 60;
  s.face.assign(4, Vec3(0, 0, 0.01));
  s.skull.assign(3, Vec3::Zero());
  s.jaw.assign(3, Vec3::Zero());
  m.semantics = {s};
  m.expressions = {{"jawOpen", std::vector<Vec3>(4, Vec3(0, -1, 0))}};  // the optional EXPR section too
  m.training_ids = {"s0001"};
  // The optional CHAR section: the face in a body of six vertices, a two-bone skeleton, one
  // macro target, no eyes.
  CharacterRig& c = m.character;
  c.body = {{0, 0, 10}, {10, 0, 10}, {10, 10, 10}, {0, 10, 10}, {0, -10, 10}, {10, -10, 10}};
  c.body_faces = {{0, 1, 2, 3}, {4, 5, 1, 0}};
  c.body_uv.assign(6, Vec2(0.5, 0.5));
  c.face_body = {0, 1, 2, 3};
  c.joint_names = {"root____head", "head____head"};
  c.joints = {{5, -10, 5}, {5, 5, 5}};
  c.bones = {{"root", -1, 0, 1}, {"head", 0, 1, 0}};
  c.weights = {{{4, 5}, {1, 1}}, {{0, 1, 2, 3}, {1, 1, 1, 1}}};
  MacroTarget t;
  t.name = "african-female-young", t.ethnicity = 0, t.gender = 0, t.age = 2;
  t.vertex = {4};
  t.delta = {{0, -1, 0}};
  t.joint_delta = {{0, 0, 0}, {0, 0, 0}};
  c.macro = {t};
  const std::string bytes = model_bytes(m);
  if (auto back = model_from_bytes(bytes, "seed"); !back) return std::fprintf(stderr, "%s\n", back.error().c_str()), 1;
  std::ofstream(argv[1], std::ios::binary) << '\0' << bytes;  // first byte 0: the harness keeps the CRC
  return 0;
}
