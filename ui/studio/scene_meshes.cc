#include "scene_meshes.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "camera.h"

namespace facesculpt {
namespace {

// {vec4 position, vec4 normal} rows for a mesh; the normal's w a packed colour when `rgb` is set.
std::vector<float> vertex_rows(const std::vector<Vec3>& V, const std::vector<Vec3>& N,
                               const std::vector<float>* rgb = nullptr) {
  std::vector<float> f(V.size() * 8);
  for (size_t i = 0; i < V.size(); ++i) {
    for (int c = 0; c < 3; ++c) f[8 * i + c] = float(V[i][c]), f[8 * i + 4 + c] = float(N[i][c]);
    f[8 * i + 3] = 1;
    f[8 * i + 7] = rgb ? (*rgb)[i] : 0;
  }
  return f;
}

// The texture's colour at each texture coordinate (bottom-up, as OBJ), nearest texel, packed as
// r * 65536 + g * 256 + b.
std::vector<float> sampled_colours(const Image& tex, const std::vector<Vec2>& uv) {
  std::vector<float> out;
  for (const Vec2& t : uv) {
    const int x = std::clamp(int(t.x() * tex.width), 0, tex.width - 1);
    const int y = std::clamp(int((1 - t.y()) * tex.height), 0, tex.height - 1);
    const unsigned char* p = &tex.rgb[(size_t(y) * tex.width + x) * 3];
    out.push_back(float(p[0] * 65536 + p[1] * 256 + p[2]));
  }
  return out;
}

std::vector<std::vector<int>> polygons(const std::vector<Triangle>& T) {
  std::vector<std::vector<int>> F;
  for (const Triangle& t : T) F.push_back({t.a, t.b, t.c});
  return F;
}

Result<Buffer> upload_buffer(VulkanContext* ctx, const void* data, size_t bytes, VkBufferUsageFlags usage) {
  auto b = ctx->create_buffer(bytes, usage, MemoryUse::kUpload);
  if (!b) return b;
  if (auto st = b->write(0, data, bytes); !st) return st;
  return b;
}

Status upload_indices(VulkanContext* ctx, const std::vector<Triangle>& T, GpuMesh* mesh) {
  std::vector<uint32_t> idx;
  for (const Triangle& t : T) idx.insert(idx.end(), {uint32_t(t.a), uint32_t(t.b), uint32_t(t.c)});
  auto b = upload_buffer(ctx, idx.data(), idx.size() * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
  if (!b) return b;
  mesh->indices = std::move(*b);
  mesh->count = uint32_t(idx.size());
  return Ok{};
}

// A unit sphere, for the region of influence.
Status upload_sphere(VulkanContext* ctx, GpuMesh* mesh) {
  const int rings = 16, segments = 32;
  std::vector<Vec3> V;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j <= segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
      V.push_back(Vec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)));
    }
  std::vector<Triangle> T;
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const int a = i * (segments + 1) + j, b = a + segments + 1;
      T.push_back({a, b, a + 1});
      T.push_back({a + 1, b, b + 1});
    }
  const std::vector<float> rows = vertex_rows(V, V);
  auto vb = upload_buffer(ctx, rows.data(), rows.size() * 4, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
  if (!vb) return vb;
  mesh->vertices = std::move(*vb);
  return upload_indices(ctx, T, mesh);
}

}  // namespace

Result<std::unique_ptr<SceneMeshes>> SceneMeshes::create(VulkanContext* ctx, const Model& model, VulkanSolver* vulkan) {
  std::unique_ptr<SceneMeshes> m(new SceneMeshes());
  m->ctx_ = ctx;
  m->vulkan_ = vulkan;
  m->model_ = &model;
  m->face_tris_ = triangulate(model.faces);
  m->skull_polygons_ = polygons(model.skull.triangles);
  m->jaw_polygons_ = polygons(model.jaw.triangles);
  using Mesh = std::pair<const std::vector<Triangle>*, GpuMesh*>;
  for (auto [T, mesh] : {Mesh{&m->face_tris_, &m->face_}, Mesh{&model.skull.triangles, &m->skull_},
                         Mesh{&model.jaw.triangles, &m->jaw_}})
    if (auto st = upload_indices(ctx, *T, mesh); !st) return fail("index buffers: " + st.error());
  if (auto st = upload_sphere(ctx, &m->sphere_); !st) return fail("sphere buffers: " + st.error());
  if (!model.character.empty()) {
    // The body's own polygons (after the face's in the character's list) and those of the neck
    // and shoulders: a vertex on the face or above the field's end (60 mm below the clavicles).
    m->topology_ = character_topology(model, model.faces, int(model.mean_face.size()));
    const CharacterTopology& t = m->topology_;
    m->field_ = std::make_unique<BodyField>(model.character);
    m->body_polygons_.assign(t.F.begin() + model.faces.size(), t.F.end());
    auto high = [&](int v) {
      const int k = v - t.face_vertices;
      return k < 0 || k >= int(t.body_vertex.size()) ||
             model.character.body[t.body_vertex[k]].y() >= m->field_->fade_end_y();
    };
    std::vector<std::vector<int>> neck;
    for (const auto& f : m->body_polygons_)
      if (std::any_of(f.begin(), f.end(), high)) neck.push_back(f);
    if (auto st = upload_indices(ctx, triangulate(m->body_polygons_), &m->body_); !st)
      return fail("body: " + st.error());
    if (auto st = upload_indices(ctx, triangulate(neck), &m->neck_); !st) return fail("neck: " + st.error());
    // The eyes: the proxy refined so that its vertices hold the iris (a 96-vertex proxy would
    // show a smear), coloured from the texture once.
    const EyeProxy& e = model.character.eyes;
    auto tex = decode_png(e.texture_png, "the model's eye texture");
    if (!tex) return tex;
    m->eye_refined_ = catmull_clark(int(e.uv.size()), e.F, 3);
    m->eye_rgb_ = sampled_colours(*tex, subdivide_uvs(m->eye_refined_, e.uv));
    if (auto st = upload_indices(ctx, triangulate(m->eye_refined_.F), &m->eyes_); !st)
      return fail("eyes: " + st.error());
    for (const HelperMesh& h : model.helpers)
      if (GpuMesh* g = m->helper_mesh(h.name))
        if (auto st = upload_indices(ctx, triangulate(h.F), g); !st) return fail(h.name + ": " + st.error());
  }
  return m;
}

GpuMesh* SceneMeshes::helper_mesh(const std::string& name) {
  return name == "teeth_upper"   ? &teeth_upper_
         : name == "teeth_lower" ? &teeth_lower_
         : name == "tongue"      ? &tongue_
                                 : nullptr;
}

Status SceneMeshes::refresh_character(const Editor& editor) {
  if (!field_ || editor.in_gesture()) return Ok{};
  // Positions only: what the export adds (weights, texture coordinates, morph targets) is not drawn.
  const Model& model = editor.model();
  const ExportedHead h = exported_head(editor);
  const CharacterPose pose = character_pose(model, *field_, topology_, h.face, character_labels(model, editor),
                                            h.joint_position[int(Joint::kJaw)],
                                            {h.joint_position[int(Joint::kEyeL)], h.joint_position[int(Joint::kEyeR)]});
  // The body buffer holds the whole character (the seam's polygons reach into the face's
  // vertices); the face itself is drawn from its own buffer.
  std::vector<std::vector<int>> all = model.faces;
  all.insert(all.end(), body_polygons_.begin(), body_polygons_.end());
  if (auto st = write_vertices(&body_, pose.V, all); !st) return st;
  std::vector<int> eye_joint;
  const std::vector<Vec3> eyes = eye_proxy_positions(model, h, &eye_joint);
  if (auto st = write_vertices(&eyes_, subdivide_positions(eye_refined_, eyes), eye_refined_.F, &eye_rgb_); !st)
    return st;
  for (const PlacedHelper& x : h.helpers)
    if (GpuMesh* g = helper_mesh(x.name))
      if (auto st = write_vertices(g, x.V, x.F); !st) return st;
  return Ok{};
}

// Writes the rows into the mesh's vertex buffer, reusing it when the size fits (frames wait
// for their fence, so nothing reads it meanwhile).
Status SceneMeshes::write_vertices(GpuMesh* mesh, const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F,
                                   const std::vector<float>* rgb) {
  const auto rows = vertex_rows(V, vertex_normals(V, F), rgb);
  const size_t bytes = rows.size() * 4;
  if (mesh->vertices.handle() && mesh->vertices.size() >= bytes) return mesh->vertices.write(0, rows.data(), bytes);
  auto buf = upload_buffer(ctx_, rows.data(), bytes, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
  if (!buf) return buf;
  mesh->vertices = std::move(*buf);
  return Ok{};
}

Status SceneMeshes::refresh_bones(const Editor& editor) {
  const BoneState& b = editor.bones();
  if (bones_shown_ && b.skull == shown_bones_.skull && b.jaw == shown_bones_.jaw) return Ok{};
  if (auto st = write_vertices(&skull_, b.skull, skull_polygons_); !st) return st;
  if (auto st = write_vertices(&jaw_, b.jaw, jaw_polygons_); !st) return st;
  jaw_drawn_ = b.jaw;
  for (Vec3& v : jaw_drawn_) v.x() += kBonesBeside;
  jaw_bvh_.reset();
  shown_bones_ = b;
  bones_shown_ = true;
  return Ok{};
}

Status SceneMeshes::refresh(const Editor& editor) {
  if (auto st = refresh_bones(editor); !st) return st;
  if (auto st = refresh_character(editor); !st) return fail("the character: " + st.error());
  face_bvh_.reset();
  shapes_.clear();  // an expression preview carries its shapes onto the new face
  preview_weights_.clear();
  // The device failed and the editor went on on the CPU: the host's face is drawn from now on.
  if (vulkan_ && editor.solver() != vulkan_) vulkan_ = nullptr;
  if (vulkan_) {
    face_stale_ = true;
    return Ok{};
  }
  face_now_ = editor.face();
  face_stale_ = false;
  return write_vertices(&face_, face_now_, editor.model().faces);
}

const std::vector<Vec3>* SceneMeshes::face() {
  if (vulkan_ && face_stale_) {
    auto X = vulkan_->read_face();
    if (!X) {
      error_ = "reading the face for picking: " + X.error();
      return nullptr;
    }
    face_now_ = std::move(*X);
    face_stale_ = false;
    ++face_reads_;
  }
  return &face_now_;
}

const TriangleBvh* SceneMeshes::face_bvh() {
  if (!face_bvh_) {
    const std::vector<Vec3>* X = face();
    if (!X) return nullptr;
    face_bvh_ = std::make_unique<TriangleBvh>(*X, face_tris_);
  }
  return face_bvh_.get();
}

const TriangleBvh* SceneMeshes::jaw_bvh() {
  if (bones_on_face_) return nullptr;
  if (!jaw_bvh_ && bones_shown_) jaw_bvh_ = std::make_unique<TriangleBvh>(jaw_drawn_, model_->jaw.triangles);
  return jaw_bvh_.get();
}

Status SceneMeshes::preview(const Editor& editor, const std::vector<double>& weights) {
  // During a gesture the live face is drawn: carrying the shapes onto every frame's face would
  // put a transfer (1.75 s at paper scale) into the frame loop.
  previewing_ = !editor.in_gesture() && std::any_of(weights.begin(), weights.end(), [](double w) { return w != 0; });
  if (!previewing_ || weights == preview_weights_) return Ok{};
  const std::vector<Vec3>* X = face();
  if (!X) return fail(error_);
  if (shapes_.empty()) {
    auto morphs = expression_morphs(editor.model(), *X);
    if (!morphs) return morphs;
    for (FaceMorph& f : *morphs) shapes_.push_back(std::move(f.delta));
  }
  std::vector<Vec3> shown = *X;
  for (size_t e = 0; e < std::min(weights.size(), shapes_.size()); ++e)
    if (weights[e] != 0)
      for (size_t v = 0; v < shown.size(); ++v) shown[v] += weights[e] * shapes_[e][v];
  if (auto st = write_vertices(&preview_, shown, editor.model().faces); !st) return st;
  preview_weights_ = weights;
  return Ok{};
}

std::vector<MeshDraw> SceneMeshes::draws(int focus, const DragTool& tool, Body body) const {
  const float beside = float(kBonesBeside);
  std::vector<MeshDraw> d(3);
  const VkBuffer face = previewing_ ? preview_.vertices.handle()
                        : vulkan_   ? vulkan_->face_buffer()
                                    : face_.vertices.handle();
  // With the bones on the face the skin turns see-through (blended after the opaque meshes,
  // without depth writes) over them, so the skin's relation to the bone shows.
  const bool xray = bones_on_face_;
  const float skin_alpha = xray ? 0.35f : 1.f, x = xray ? 0.f : beside;
  d[0] = {face, face_.indices.handle(), face_.count, {0.86f, 0.70f, 0.62f, skin_alpha}, {0, 0, 0}, 1, xray};
  d[1] = {
      skull_.vertices.handle(), skull_.indices.handle(), skull_.count, {0.90f, 0.88f, 0.80f, 1}, {x, 0, 0}, 1, false};
  d[2] = {jaw_.vertices.handle(), jaw_.indices.handle(), jaw_.count, {0.82f, 0.80f, 0.72f, 1}, {x, 0, 0}, 1, false};
  if (body_.vertices.handle()) {
    const GpuMesh& b = body == Body::kWhole ? body_ : neck_;
    if (body != Body::kHidden)
      d.push_back({body_.vertices.handle(),
                   b.indices.handle(),
                   b.count,
                   {0.86f, 0.70f, 0.62f, skin_alpha},
                   {0, 0, 0},
                   1,
                   xray});
    d.push_back(
        {eyes_.vertices.handle(), eyes_.indices.handle(), eyes_.count, {1, 1, 1, 1}, {0, 0, 0}, 1, false, true});
    for (const GpuMesh* g : {&teeth_upper_, &teeth_lower_})
      d.push_back({g->vertices.handle(), g->indices.handle(), g->count, {0.95f, 0.93f, 0.86f, 1}, {0, 0, 0}, 1, false});
    d.push_back({tongue_.vertices.handle(),
                 tongue_.indices.handle(),
                 tongue_.count,
                 {0.75f, 0.36f, 0.38f, 1},
                 {0, 0, 0},
                 1,
                 false});
  }
  // Picking read the face the focus was found on (a gesture keeps the one it began on: its
  // region is centred there).
  if (focus < 0 || size_t(focus) >= face_now_.size()) return d;
  const Vec3 c = face_now_[focus];
  for (auto [r, a] : {std::pair{tool.inner, 0.28f}, std::pair{tool.outer, 0.12f}})
    d.push_back({sphere_.vertices.handle(),
                 sphere_.indices.handle(),
                 sphere_.count,
                 {0.35f, 0.6f, 1.0f, a},
                 {float(c.x()), float(c.y()), float(c.z())},
                 float(r),
                 true});
  return d;
}

Scene SceneMeshes::scene(const View& view, const Editor& editor) {
  return {view, this, editor.jaw_translate(), editor.jaw_rotate_deg(), editor.symmetry()};
}

}  // namespace facesculpt
