#include "model/model_io.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "atomic_output.h"
#include "model/character_reader.h"

namespace facesculpt {
namespace {

constexpr char kMagic[8] = {'F', 'S', 'M', 'O', 'D', 'E', 'L', '\0'};

// Little-endian primitives (the targets we build for are little-endian; memcpy keeps it
// alignment-safe).
class Writer {
 public:
  void u32(uint32_t v) { raw(&v, 4); }
  void u64(uint64_t v) { raw(&v, 8); }
  void i32(int32_t v) { raw(&v, 4); }
  void f64(double v) { raw(&v, 8); }
  void str(const std::string& s) {
    u32(static_cast<uint32_t>(s.size()));
    buf_ += s;
  }
  void vec3s(const std::vector<Vec3>& V) {
    u64(V.size());
    for (const Vec3& v : V)
      for (int k = 0; k < 3; ++k) f64(v[k]);
  }
  void vec2s(const std::vector<Vec2>& V) {
    u64(V.size());
    for (const Vec2& v : V)
      for (int k = 0; k < 2; ++k) f64(v[k]);
  }
  void ints(const std::vector<int>& v) {
    u64(v.size());
    for (int x : v) i32(x);
  }
  void doubles(const std::vector<double>& v) {
    u64(v.size());
    for (double x : v) f64(x);
  }
  void matrix(const Eigen::MatrixXd& M) {
    u64(M.rows());
    u64(M.cols());
    for (Eigen::Index j = 0; j < M.cols(); ++j)
      for (Eigen::Index i = 0; i < M.rows(); ++i) f64(M(i, j));
  }
  void vector(const Eigen::VectorXd& v) { matrix(v); }
  void polygons(const std::vector<std::vector<int>>& F) {
    u64(F.size());
    for (const auto& f : F) ints(f);
  }
  // Single precision where a double's digits carry nothing (MakeHuman's offsets and weights,
  // given to 5 decimals): half the size of the character's largest section.
  void vec3fs(const std::vector<Vec3>& V) {
    u64(V.size());
    for (const Vec3& v : V)
      for (int k = 0; k < 3; ++k) {
        const float f = static_cast<float>(v[k]);
        raw(&f, 4);
      }
  }
  void floats(const std::vector<double>& v) {
    u64(v.size());
    for (double x : v) {
      const float f = static_cast<float>(x);
      raw(&f, 4);
    }
  }
  void strs(const std::vector<std::string>& v) {
    u64(v.size());
    for (const std::string& x : v) str(x);
  }
  void raw(const void* p, size_t n) { buf_.append(static_cast<const char*>(p), n); }
  std::string& buf() { return buf_; }

 private:
  std::string buf_;
};

constexpr uint64_t kMaxDimension = 1ull << 31;  // rows or columns of a stored matrix

class Reader {
 public:
  Reader(const char* p, size_t n) : p_(p), end_(p + n) {}
  bool ok() const { return ok_; }
  bool done() const { return p_ == end_; }
  uint32_t u32() { return scalar<uint32_t>(); }
  uint64_t u64() { return scalar<uint64_t>(); }
  int32_t i32() { return scalar<int32_t>(); }
  double f64() { return scalar<double>(); }
  std::string str() {
    uint32_t n = u32();
    if (!need(n)) return {};
    std::string s(p_, n);
    p_ += n;
    return s;
  }
  std::vector<Vec3> vec3s() {
    uint64_t n = u64();
    if (!need_items(n, 24)) return {};
    std::vector<Vec3> V(n);
    for (auto& v : V)
      for (int k = 0; k < 3; ++k) v[k] = f64();
    return V;
  }
  std::vector<Vec2> vec2s() {
    uint64_t n = u64();
    if (!need_items(n, 16)) return {};
    std::vector<Vec2> V(n);
    for (auto& v : V)
      for (int k = 0; k < 2; ++k) v[k] = f64();
    return V;
  }
  std::vector<int> ints() {
    uint64_t n = u64();
    if (!need_items(n, 4)) return {};
    std::vector<int> v(n);
    for (int& x : v) x = i32();
    return v;
  }
  std::vector<double> doubles() {
    uint64_t n = u64();
    if (!need_items(n, 8)) return {};
    std::vector<double> v(n);
    for (double& x : v) x = f64();
    return v;
  }
  Eigen::MatrixXd matrix() {
    uint64_t r = u64(), c = u64();
    // Each dimension bounded on its own too: 0 x 2^40 passes the product's checks, and the
    // fill loop below would then turn over the empty columns for hours (found by fuzz_model).
    if (r > kMaxDimension || c > kMaxDimension) {
      ok_ = false;
      return {};
    }
    if (c != 0 && r > (1ull << 40) / c) {
      ok_ = false;
      return {};
    }
    if (!need_items(r * c, 8)) return {};
    if (r == 0 || c == 0) return Eigen::MatrixXd(Eigen::Index(r), Eigen::Index(c));
    Eigen::MatrixXd M(r, c);
    for (uint64_t j = 0; j < c; ++j)
      for (uint64_t i = 0; i < r; ++i) M(i, j) = f64();
    return M;
  }
  Eigen::VectorXd vector() {
    Eigen::MatrixXd M = matrix();
    if (M.cols() > 1) ok_ = false;
    return M.cols() == 1 ? Eigen::VectorXd(M.col(0)) : Eigen::VectorXd();
  }
  std::vector<Vec3> vec3fs() {
    uint64_t n = u64();
    if (!need_items(n, 12)) return {};
    std::vector<Vec3> V(n);
    for (auto& v : V)
      for (int k = 0; k < 3; ++k) v[k] = f32();
    return V;
  }
  std::vector<double> floats() {
    uint64_t n = u64();
    if (!need_items(n, 4)) return {};
    std::vector<double> v(n);
    for (double& x : v) x = f32();
    return v;
  }
  std::vector<std::string> strs() {
    uint64_t n = u64();
    if (!need_items(n, 4)) return {};
    std::vector<std::string> v;
    for (uint64_t i = 0; i < n && ok_; ++i) v.push_back(str());
    return v;
  }
  float f32() { return scalar<float>(); }
  std::vector<std::vector<int>> polygons() {
    uint64_t n = u64();
    if (!need_items(n, 8)) return {};
    std::vector<std::vector<int>> F(n);
    for (auto& f : F) f = ints();
    return F;
  }

 private:
  // n items of `size` bytes each are left to read: checked before anything is allocated, and
  // without computing n * size, which a hostile count overflows into a small number.
  bool need_items(uint64_t n, uint64_t size) {
    if (!ok_ || n > static_cast<uint64_t>(end_ - p_) / size) ok_ = false;
    return ok_;
  }
  bool need(uint64_t n) {
    if (!ok_ || n > static_cast<uint64_t>(end_ - p_)) ok_ = false;
    return ok_;
  }
  void raw(void* out, size_t n) {
    if (!need(n)) return;
    std::memcpy(out, p_, n);
    p_ += n;
  }
  template <class T>
  T scalar() {  // 0 once the input is short
    T v = 0;
    raw(&v, sizeof v);
    return v;
  }
  const char* p_;
  const char* end_;
  bool ok_ = true;
};

void write_bone(Writer& w, const BoneModel& b) {
  w.str(b.name);
  w.vec3s(b.mean);
  w.u64(b.triangles.size());
  for (const Triangle& t : b.triangles) {
    w.i32(t.a);
    w.i32(t.b);
    w.i32(t.c);
  }
  w.matrix(b.modes);
  w.vector(b.variance);
  w.matrix(b.rest_rotation);
  w.vec3s({b.rest_translation, b.pivot});
}

BoneModel read_bone(Reader& r) {
  BoneModel b;
  b.name = r.str();
  b.mean = r.vec3s();
  uint64_t n = r.u64();
  for (uint64_t i = 0; i < n && r.ok(); ++i) {
    Triangle t{r.i32(), r.i32(), r.i32()};
    b.triangles.push_back(t);
  }
  b.modes = r.matrix();
  b.variance = r.vector();
  Eigen::MatrixXd R = r.matrix();
  if (R.rows() == 3 && R.cols() == 3) b.rest_rotation = R;
  auto tp = r.vec3s();
  if (tp.size() == 2) {
    b.rest_translation = tp[0];
    b.pivot = tp[1];
  }
  return b;
}

// The character (format 3): body, skeleton, weights, macro targets, eyes, labels.
void write_character(Writer& w, const CharacterRig& c) {
  w.vec3s(c.body);
  w.polygons(c.body_faces);
  w.vec2s(c.body_uv);
  w.ints(c.face_body);
  w.strs(c.joint_names);
  w.vec3s(c.joints);
  w.u64(c.bones.size());
  for (size_t b = 0; b < c.bones.size(); ++b) {
    w.str(c.bones[b].name);
    w.ints({c.bones[b].parent, c.bones[b].head, c.bones[b].tail});
    w.ints(c.weights[b].vertex);
    w.floats(c.weights[b].weight);
  }
  w.u64(c.macro.size());
  for (const MacroTarget& t : c.macro) {
    w.str(t.name);
    w.ints({t.ethnicity, t.gender, t.age, t.body_weight});
    w.ints(t.vertex);
    w.vec3fs(t.delta);
    w.vec3fs(t.joint_delta);
  }
  w.doubles({c.reference_bmi, c.weight_per_bmi, c.mean.age, c.mean.gender, c.mean.ethnic[0], c.mean.ethnic[1],
             c.mean.ethnic[2], c.mean.bmi});
  w.polygons(c.eyes.F);
  w.vec2s(c.eyes.uv);
  w.strs(c.eyes.helper);
  w.ints(c.eyes.local);
  w.str(c.eyes.texture_png);
}

CharacterRig read_character(Reader& r) {
  CharacterRig c;
  c.body = r.vec3s();
  c.body_faces = r.polygons();
  c.body_uv = r.vec2s();
  c.face_body = r.ints();
  c.joint_names = r.strs();
  c.joints = r.vec3s();
  uint64_t n = r.u64();
  for (uint64_t i = 0; i < n && r.ok(); ++i) {
    SkeletonBone b;
    b.name = r.str();
    const std::vector<int> x = r.ints();
    if (x.size() == 3) b.parent = x[0], b.head = x[1], b.tail = x[2];
    else b.head = -1;  // rejected by check_character
    BoneWeights w;
    w.vertex = r.ints();
    w.weight = r.floats();
    c.bones.push_back(std::move(b));
    c.weights.push_back(std::move(w));
  }
  n = r.u64();
  for (uint64_t i = 0; i < n && r.ok(); ++i) {
    MacroTarget t;
    t.name = r.str();
    const std::vector<int> x = r.ints();
    if (x.size() == 4) t.ethnicity = x[0], t.gender = x[1], t.age = x[2], t.body_weight = x[3];
    else t.gender = -1;  // rejected by check_character
    t.vertex = r.ints();
    t.delta = r.vec3fs();
    t.joint_delta = r.vec3fs();
    c.macro.push_back(std::move(t));
  }
  const std::vector<double> d = r.doubles();
  if (d.size() == 8) {
    c.reference_bmi = d[0];
    c.weight_per_bmi = d[1];
    c.mean = {d[2], d[3], {d[4], d[5], d[6]}, d[7]};
  } else {
    c.reference_bmi = NAN;  // rejected by check_character
  }
  c.eyes.F = r.polygons();
  c.eyes.uv = r.vec2s();
  c.eyes.helper = r.strs();
  c.eyes.local = r.ints();
  c.eyes.texture_png = r.str();
  return c;
}

// Sections, in file order: tag and contents.
std::vector<std::pair<std::string, std::string>> sections(const Model& m) {
  std::vector<std::pair<std::string, std::string>> out;
  auto add = [&](const char* tag, auto&& fill) {
    Writer w;
    fill(w);
    out.push_back({tag, std::move(w.buf())});
  };
  add("META", [&](Writer& w) {
    w.i32(m.modes);
    w.i32(m.subdivisions);
    w.u64(m.seed);
    w.u64(m.training_ids.size());
    for (const auto& s : m.training_ids) w.str(s);
    w.u64(m.holdout_ids.size());
    for (const auto& s : m.holdout_ids) w.str(s);
  });
  add("MESH", [&](Writer& w) {
    w.vec3s(m.mean_face);
    w.polygons(m.faces);
    w.vec3s(m.normals);
    w.ints(m.mirror);
    w.u64(m.landmarks.size());
    for (const auto& [name, v] : m.landmarks) {
      w.str(name);
      w.i32(v);
    }
  });
  add("PTCH", [&](Writer& w) {
    w.u64(m.patches.size());
    for (const Patch& p : m.patches) {
      w.ints(p.vertices);
      w.doubles(p.weight);
      w.ints(p.neighbours);
      w.vec3s({p.centroid});
      w.matrix(p.mean);
      w.matrix(p.modes);
      w.vector(p.variance);
      w.f64(p.variance_captured);
    }
  });
  add("ANAT", [&](Writer& w) {
    w.u64(m.samples.size());
    for (const AnatomicalSample& a : m.samples) {
      w.i32(a.vertex);
      w.i32(a.patch);
      w.i32(a.local);
      w.i32(a.bone);
      w.i32(a.triangle);
      w.vec3s({a.barycentric, a.normal, a.frame});
      w.f64(a.thickness);
      w.vector(a.d_thickness);
      w.matrix(a.d_point);
      w.matrix(a.d_normal);
    }
  });
  add("BONE", [&](Writer& w) {
    write_bone(w, m.skull);
    write_bone(w, m.jaw);
  });
  add("SEMA", [&](Writer& w) {
    w.u64(m.semantics.size());
    for (const SemanticDirection& d : m.semantics) {
      w.str(d.name);
      w.str(d.unit);
      w.f64(d.lo);
      w.f64(d.hi);
      w.vec3s(d.face);
      w.vec3s(d.skull);
      w.vec3s(d.jaw);
    }
  });
  // Added in format 2, and only when the model has them: a reader finds no section for none.
  if (!m.uv.empty()) add("UVCO", [&](Writer& w) { w.vec2s(m.uv); });
  if (!m.helpers.empty())
    add("HELP", [&](Writer& w) {
      w.u64(m.helpers.size());
      for (const HelperMesh& h : m.helpers) {
        w.str(h.name);
        w.vec3s(h.V);
        w.polygons(h.F);
        w.vec2s(h.uv);
        w.i32(h.bone);
        w.ints(h.anchors);
      }
    });
  // Each anatomical sample's share of E_A. Older models have none: their samples weigh 1.
  if (!m.samples.empty())
    add("AWGT", [&](Writer& w) {
      std::vector<double> weight;
      for (const AnatomicalSample& a : m.samples) weight.push_back(a.weight);
      w.doubles(weight);
    });
  // A symmetric model's patch partners. Older and asymmetric models have none.
  if (!m.patch_mirror.empty()) add("PMIR", [&](Writer& w) { w.ints(m.patch_mirror); });
  // Sparse: each shape as the vertices it moves (most leave most of the head alone).
  if (!m.expressions.empty())
    add("EXPR", [&](Writer& w) {
      w.u64(m.expressions.size());
      for (const Expression& e : m.expressions) {
        std::vector<int> index;
        std::vector<Vec3> value;
        for (size_t v = 0; v < e.delta.size(); ++v)
          if (e.delta[v] != Vec3::Zero()) index.push_back(static_cast<int>(v)), value.push_back(e.delta[v]);
        w.str(e.name);
        w.ints(index);
        w.vec3s(value);
      }
    });
  if (!m.character.empty()) add("CHAR", [&](Writer& w) { write_character(w, m.character); });
  return out;
}

// Indices inside the helpers stay in range (their faces over their own vertices, their anchors
// on the face), what carries them is known.
Status check_helpers(const Model& m, const std::string& where) {
  const int nv = static_cast<int>(m.mean_face.size());
  for (const HelperMesh& h : m.helpers) {
    const int nh = static_cast<int>(h.V.size());
    if (h.bone != kFollowsSkin && h.bone != kFollowsJaw && h.bone != kFollowsSkull)
      return fail(where + ": helper " + h.name + " has bone " + std::to_string(h.bone));
    if (!h.uv.empty() && static_cast<int>(h.uv.size()) != nh)
      return fail(where + ": helper " + h.name + ": texture coordinate count differs from its vertices'");
    for (const auto& f : h.F)
      for (int v : f)
        if (v < 0 || v >= nh) return fail(where + ": helper " + h.name + ": face index out of range");
    for (int v : h.anchors)
      if (v < 0 || v >= nv) return fail(where + ": helper " + h.name + ": anchor vertex out of range");
    if (h.bone == kFollowsSkin && h.anchors.size() < 3)
      return fail(where + ": helper " + h.name + " has fewer than 3 anchors");
  }
  return Ok{};
}

}  // namespace

std::string model_bytes(const Model& m) {
  Writer w;
  w.raw(kMagic, 8);
  w.u32(Model::kFormatVersion);
  auto secs = sections(m);
  w.u32(static_cast<uint32_t>(secs.size()));
  for (const auto& [tag, body] : secs) {
    w.raw(tag.data(), 4);
    w.u64(body.size());
    w.raw(body.data(), body.size());
  }
  uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(w.buf().data()), static_cast<uInt>(w.buf().size()));
  w.u32(static_cast<uint32_t>(crc));
  return std::move(w.buf());
}

Result<Model> model_from_bytes(const std::string& bytes, const std::string& where) {
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 8) != 0)
    return fail(where + ": not a facesculpt model (wrong magic)");
  if (bytes.size() < 20) return fail(where + ": truncated model file");
  Reader head(bytes.data() + 8, bytes.size() - 8);
  const uint32_t version = head.u32();
  if (version < Model::kOldestFormatVersion || version > Model::kFormatVersion)
    return fail(where + ": model format version " + std::to_string(version) + " is not supported (this build reads " +
                std::to_string(Model::kOldestFormatVersion) + " to " + std::to_string(Model::kFormatVersion) + ")");
  const uint32_t count = head.u32();
  // Walk the section table first: sizes must fit the file exactly, then the checksum must match.
  size_t pos = 16;
  std::vector<std::pair<std::string, std::pair<size_t, size_t>>> table;
  for (uint32_t i = 0; i < count; ++i) {
    if (pos + 12 > bytes.size()) return fail(where + ": truncated model file (section table)");
    std::string tag = bytes.substr(pos, 4);
    uint64_t size;
    std::memcpy(&size, bytes.data() + pos + 4, 8);
    pos += 12;
    if (size > bytes.size() - pos) return fail(where + ": truncated model file (section " + tag + ")");
    table.push_back({tag, {pos, static_cast<size_t>(size)}});
    pos += size;
  }
  if (pos + 4 != bytes.size())
    return fail(where + (pos + 4 > bytes.size() ? ": truncated model file (no checksum)"
                                                : ": trailing bytes after the checksum"));
  uint32_t stored;
  std::memcpy(&stored, bytes.data() + pos, 4);
  uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(pos));
  if (static_cast<uint32_t>(crc) != stored) return fail(where + ": checksum mismatch (file corrupted)");

  Model m;
  std::map<std::string, bool> seen;
  std::vector<double> sample_weight;  // AWGT, applied once ANAT is read
  bool have_sample_weight = false;
  for (const auto& [tag, span] : table) {
    Reader r(bytes.data() + span.first, span.second);
    seen[tag] = true;
    if (tag == "META") {
      m.modes = r.i32();
      m.subdivisions = r.i32();
      m.seed = r.u64();
      uint64_t n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) m.training_ids.push_back(r.str());
      n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) m.holdout_ids.push_back(r.str());
    } else if (tag == "MESH") {
      m.mean_face = r.vec3s();
      m.faces = r.polygons();
      m.normals = r.vec3s();
      m.mirror = r.ints();
      uint64_t n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) {
        std::string name = r.str();
        m.landmarks[name] = r.i32();
      }
    } else if (tag == "PTCH") {
      uint64_t n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) {
        Patch p;
        p.vertices = r.ints();
        p.weight = r.doubles();
        p.neighbours = r.ints();
        auto c = r.vec3s();
        if (c.size() == 1) p.centroid = c[0];
        p.mean = r.matrix();
        p.modes = r.matrix();
        p.variance = r.vector();
        p.variance_captured = r.f64();
        m.patches.push_back(std::move(p));
      }
    } else if (tag == "ANAT") {
      uint64_t n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) {
        AnatomicalSample a;
        a.vertex = r.i32();
        a.patch = r.i32();
        a.local = r.i32();
        a.bone = r.i32();
        a.triangle = r.i32();
        auto bn = r.vec3s();
        if (bn.size() == 3) {
          a.barycentric = bn[0];
          a.normal = bn[1];
          a.frame = bn[2];
        } else {
          return fail(where + ": section ANAT is malformed");
        }
        a.thickness = r.f64();
        a.d_thickness = r.vector();
        a.d_point = r.matrix();
        a.d_normal = r.matrix();
        m.samples.push_back(std::move(a));
      }
    } else if (tag == "BONE") {
      m.skull = read_bone(r);
      m.jaw = read_bone(r);
    } else if (tag == "SEMA") {
      uint64_t n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) {
        SemanticDirection d;
        d.name = r.str();
        d.unit = r.str();
        d.lo = r.f64();
        d.hi = r.f64();
        d.face = r.vec3s();
        d.skull = r.vec3s();
        d.jaw = r.vec3s();
        m.semantics.push_back(std::move(d));
      }
    } else if (tag == "UVCO") {
      m.uv = r.vec2s();
    } else if (tag == "HELP") {
      uint64_t n = r.u64();
      for (uint64_t i = 0; i < n && r.ok(); ++i) {
        HelperMesh h;
        h.name = r.str();
        h.V = r.vec3s();
        h.F = r.polygons();
        h.uv = r.vec2s();
        h.bone = r.i32();
        h.anchors = r.ints();
        m.helpers.push_back(std::move(h));
      }
    } else if (tag == "CHAR") {
      m.character = read_character(r);
      if (m.character.empty()) return fail(where + ": section CHAR has no body");
    } else if (tag == "AWGT") {
      sample_weight = r.doubles();
      have_sample_weight = true;
    } else if (tag == "PMIR") {
      m.patch_mirror = r.ints();
    } else if (tag == "EXPR") {
      uint64_t n = r.u64();
      const size_t nv = m.mean_face.size();  // MESH comes first
      for (uint64_t i = 0; i < n && r.ok(); ++i) {
        Expression e;
        e.name = r.str();
        const std::vector<int> index = r.ints();
        const std::vector<Vec3> value = r.vec3s();
        if (!r.ok() || index.size() != value.size()) return fail(where + ": section EXPR is malformed");
        e.delta.assign(nv, Vec3::Zero());
        for (size_t k = 0; k < index.size(); ++k) {
          if (index[k] < 0 || static_cast<size_t>(index[k]) >= nv)
            return fail(where + ": expression " + e.name + ": vertex out of range");
          e.delta[index[k]] = value[k];
        }
        m.expressions.push_back(std::move(e));
      }
    } else {
      continue;  // a section from a newer minor writer: skipped
    }
    if (!r.ok() || !r.done()) return fail(where + ": section " + tag + " is malformed");
  }
  for (const char* tag : {"META", "MESH", "PTCH", "ANAT", "BONE", "SEMA"})
    if (!seen[tag]) return fail(where + ": section " + tag + " is missing");
  if (have_sample_weight) {
    if (sample_weight.size() != m.samples.size())
      return fail(where + ": section AWGT has " + std::to_string(sample_weight.size()) + " weights for " +
                  std::to_string(m.samples.size()) + " anatomical samples");
    for (size_t j = 0; j < sample_weight.size(); ++j) {
      // A weight is an area in units of kAnatomyUnitArea: positive, and no sample outweighs a
      // whole head's skin.
      if (!(sample_weight[j] > 0 && sample_weight[j] < 1e6))
        return fail(where + ": anatomical sample " + std::to_string(j) + " has weight " +
                    std::to_string(sample_weight[j]) + " (section AWGT; must be in (0, 1e6))");
      m.samples[j].weight = sample_weight[j];
    }
  }
  // Cross-checks that keep later code from indexing out of bounds.
  const int nv = static_cast<int>(m.mean_face.size());
  for (const auto& f : m.faces)
    for (int v : f)
      if (v < 0 || v >= nv) return fail(where + ": face index out of range");
  if (!m.uv.empty() && static_cast<int>(m.uv.size()) != nv)
    return fail(where + ": texture coordinate count differs from the face's");
  if (!m.mirror.empty()) {
    if (static_cast<int>(m.mirror.size()) != nv)
      return fail(where + ": section MESH: the mirror map has not one entry per vertex");
    for (int u : m.mirror)
      if (u < 0 || u >= nv) return fail(where + ": section MESH: mirror vertex " + std::to_string(u) + " out of range");
  }
  if (!m.patch_mirror.empty()) {
    const int K = static_cast<int>(m.patches.size());
    if (static_cast<int>(m.patch_mirror.size()) != K)
      return fail(where + ": section PMIR has not one partner per patch");
    for (int k = 0; k < K; ++k)
      if (m.patch_mirror[k] < 0 || m.patch_mirror[k] >= K || m.patch_mirror[m.patch_mirror[k]] != k)
        return fail(where + ": section PMIR: patch " + std::to_string(k) +
                    "'s partner is not a patch whose partner it is");
  }
  if (auto st = check_helpers(m, where); !st) return st;
  if (!m.character.empty()) {
    // The character binds the corpus' (unsubdivided) face vertices, the first of the face.
    const size_t nv0 = m.character.face_body.size();
    if (nv0 > m.mean_face.size()) return fail(where + ": section CHAR binds more face vertices than the face has");
    if (auto st = check_character(m.character, nv0, where + " (section CHAR)"); !st) return st;
    for (size_t k = 0; k < m.character.eyes.helper.size(); ++k) {
      const auto h = std::find_if(m.helpers.begin(), m.helpers.end(),
                                  [&](const HelperMesh& x) { return x.name == m.character.eyes.helper[k]; });
      if (h == m.helpers.end() || m.character.eyes.local[k] >= static_cast<int>(h->V.size()))
        return fail(where + ": section CHAR: eye vertex " + std::to_string(k) + " names no vertex of a helper");
    }
  }
  for (const Expression& e : m.expressions)
    if (static_cast<int>(e.delta.size()) != nv)
      return fail(where + ": expression " + e.name + " has not one offset per vertex");
  for (const Patch& p : m.patches) {
    if (p.weight.size() != p.vertices.size() || p.mean.rows() != static_cast<Eigen::Index>(p.vertices.size()) ||
        p.modes.rows() != 3 * p.mean.rows())
      return fail(where + ": inconsistent patch sizes");
    for (int v : p.vertices)
      if (v < 0 || v >= nv) return fail(where + ": patch vertex out of range");
  }
  return m;
}

Status save_model(const Model& model, const std::filesystem::path& path) {
  return write_file_atomic(path, model_bytes(model));
}

Result<Model> load_model(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(path.string() + ": cannot open model file");
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  return model_from_bytes(bytes, path.string());
}

}  // namespace facesculpt
