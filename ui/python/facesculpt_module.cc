// The Python module `facesculpt` (docs/python.md): a thin driver over the sculpting core, like
// the CLI and the studio. A model is loaded once; an Editor applies edit ops (dicts or JSON in
// the schema of docs/script.md, docs/design.md#edit-ops) on the backend that
// make_solver_backend gives (ui/common/solver_backend.h); faces, parameters and the CPU
// reference's energy per term, Jacobian, J^T J and gradient come back as NumPy float64 arrays,
// and on the Vulkan backend the device's J^T J and gradient (ui/python/validation.h), so that
// CPU-vs-GPU validation can be scripted. Errors are Python exceptions carrying the library's
// one-line message; an op that fails changes nothing (docs/design.md#edit-ops).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "editor/edit_op.h"
#include "editor/editor.h"
#include "editor/face_export.h"
#include "editor/session.h"
#include "model/model_io.h"
#include "solver/alm_problem.h"
#include "solver_backend.h"
#include "validation.h"

namespace py = pybind11;
using json = nlohmann::json;

namespace facesculpt::python {
namespace {

// facesculpt.Error: what the library refuses or fails at (files, solves, gestures, devices).
// Malformed ops and arguments raise ValueError.
PyObject* g_error = nullptr;

[[noreturn]] void raise(const std::string& message) {
  PyErr_SetString(g_error, message.c_str());
  throw py::error_already_set();
}
template <class T>
T take(Result<T> r) {
  if (!r) raise(r.error());
  return std::move(*r);
}
void check(const Status& st) {
  if (!st) raise(st.error());
}

// ---- NumPy arrays (float64 unless said) ----

py::array_t<double> array(std::vector<py::ssize_t> shape) { return py::array_t<double>(shape); }

py::array_t<double> points(const std::vector<Vec3>& v) {
  auto a = array({py::ssize_t(v.size()), 3});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < 3; ++c) m(i, c) = v[i][c];
  return a;
}

template <class T>
py::array_t<T> vector_array(const std::vector<T>& v) {
  py::array_t<T> a(py::ssize_t(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

// One field of every anatomical sample: (S,).
template <class T>
py::array_t<T> per_sample(const Model& m, T AnatomicalSample::*field) {
  std::vector<T> v;
  for (const AnatomicalSample& a : m.samples) v.push_back(a.*field);
  return vector_array(v);
}

py::array_t<double> matrix(const Eigen::MatrixXd& M) {
  auto a = array({M.rows(), M.cols()});
  auto m = a.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) m(i, j) = M(i, j);
  return a;
}

// ---- JSON <-> Python (ops, reports, the log) ----

json to_json(py::handle o, const std::string& where) {
  if (o.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(o)) return o.cast<bool>();
  if (py::isinstance<py::int_>(o)) {
    try {
      return o.cast<int64_t>();
    } catch (const py::cast_error&) { throw py::value_error(where + ": an integer out of range"); }
  }
  if (py::isinstance<py::float_>(o)) return o.cast<double>();  // NaN and Inf stay, for the op's own check
  if (py::isinstance<py::str>(o)) return o.cast<std::string>();
  if (py::isinstance<py::dict>(o)) {
    json j = json::object();
    for (auto [k, v] : o.cast<py::dict>()) {
      if (!py::isinstance<py::str>(k)) throw py::type_error(where + ": keys must be strings");
      j[k.cast<std::string>()] = to_json(v, where);
    }
    return j;
  }
  if (py::isinstance<py::list>(o) || py::isinstance<py::tuple>(o)) {
    json j = json::array();
    for (py::handle v : o) j.push_back(to_json(v, where));
    return j;
  }
  if (py::hasattr(o, "tolist")) return to_json(o.attr("tolist")(), where);  // NumPy arrays and scalars
  throw py::type_error(where + ": cannot be written as JSON: " + std::string(py::str(py::type::of(o))));
}

py::object from_json(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return py::none();
    case json::value_t::boolean: return py::bool_(j.get<bool>());
    case json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case json::value_t::number_float: return py::float_(j.get<double>());
    case json::value_t::string: return py::str(j.get<std::string>());
    case json::value_t::array: {
      py::list l;
      for (const json& v : j) l.append(from_json(v));
      return l;
    }
    case json::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = from_json(it.value());
      return d;
    }
    default: return py::none();
  }
}

// An op given as a dict or a JSON string, read and checked against `model`: ValueError with
// the library's message ("op (drag): ...", "op 3 (drag): ..." in a list) when it is malformed
// or does not fit.
EditOp read_op(py::handle op, const Model& model, const std::string& where = "op") {
  json j;
  if (py::isinstance<py::str>(op)) {
    try {
      j = json::parse(op.cast<std::string>());
    } catch (const json::exception& e) { throw py::value_error(where + ": not JSON: " + e.what()); }
  } else if (py::isinstance<py::dict>(op)) {
    j = to_json(op, where);
  } else {
    throw py::type_error(where + ": a dict or a JSON string, e.g. {\"op\": \"drag\", \"landmark\": \"nose_tip\", ...}");
  }
  auto r = read_edit_op(j, model, where);
  if (!r) throw py::value_error(r.error());
  return std::move(*r);
}

Gesture parse_gesture(const std::string& g) {
  if (g == "whole") return Gesture::kWhole;
  if (g == "begin") return Gesture::kBegin;
  if (g == "move") return Gesture::kMove;
  if (g == "end") return Gesture::kEnd;
  throw py::value_error("gesture '" + g + "': whole, begin, move or end");
}

py::dict report(const OpReport& r) {
  py::dict d;
  d["op"] = r.op;
  d["solved"] = r.solved;
  d["solve_ms"] = r.solve_ms;
  d["gn_iterations"] = r.gn_iterations;
  d["pcg_iterations"] = r.pcg_iterations;
  d["energy_before"] = r.energy_before;
  d["energy_after"] = r.energy_after;
  d["h2d_bytes"] = r.h2d_bytes;
  d["d2h_bytes"] = r.d2h_bytes;
  return d;
}

// ---- Patch parameters: {"R": (K, 3, 3), "t": (K, 3), "alpha": (K, M)} ----

py::dict params_dict(const std::vector<PatchParams>& P, int M) {
  const py::ssize_t K = py::ssize_t(P.size());
  auto R = array({K, 3, 3}), t = array({K, 3}), alpha = array({K, M});
  auto r = R.mutable_unchecked<3>();
  auto tt = t.mutable_unchecked<2>();
  auto al = alpha.mutable_unchecked<2>();
  for (py::ssize_t k = 0; k < K; ++k) {
    for (int i = 0; i < 3; ++i) {
      tt(k, i) = P[k].t[i];
      for (int j = 0; j < 3; ++j) r(k, i, j) = P[k].R(i, j);
    }
    for (int m = 0; m < M; ++m) al(k, m) = P[k].alpha[m];
  }
  py::dict d;
  d["R"] = R;
  d["t"] = t;
  d["alpha"] = alpha;
  return d;
}

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;

Doubles field(const py::dict& d, const char* name, std::vector<py::ssize_t> shape) {
  if (!d.contains(name)) throw py::value_error(std::string("params: needs \"") + name + "\"");
  Doubles a = d[name].cast<Doubles>();
  bool ok = a.ndim() == py::ssize_t(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = a.shape(i) == shape[i];
  if (!ok) {
    std::string s;
    for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
    throw py::value_error(std::string("params: \"") + name + "\" must have shape (" + s + ")");
  }
  for (py::ssize_t i = 0; i < a.size(); ++i)
    if (!std::isfinite(a.data()[i])) throw py::value_error(std::string("params: \"") + name + "\" has NaN or Inf");
  return a;
}

std::vector<PatchParams> params_from(const py::dict& d, const Model& model) {
  const py::ssize_t K = py::ssize_t(model.patches.size()), M = model.modes;
  Doubles R = field(d, "R", {K, 3, 3}), t = field(d, "t", {K, 3}), alpha = field(d, "alpha", {K, M});
  std::vector<PatchParams> P(K);
  for (py::ssize_t k = 0; k < K; ++k) {
    for (int i = 0; i < 3; ++i) {
      P[k].t[i] = t.at(k, i);
      for (int j = 0; j < 3; ++j) P[k].R(i, j) = R.at(k, i, j);
    }
    P[k].alpha.resize(M);
    for (py::ssize_t m = 0; m < M; ++m) P[k].alpha[m] = alpha.at(k, m);
  }
  return P;
}

py::dict normal_equations_dict(const NormalEquations& ne) {
  const py::ssize_t n = ne.n, K = ne.patches, B = py::ssize_t(ne.block_row.size());
  auto blocks = array({B, n, n});
  std::copy(ne.blocks.begin(), ne.blocks.end(), blocks.mutable_data());
  auto H = array({K * n, K * n});
  std::fill(H.mutable_data(), H.mutable_data() + H.size(), 0.0);
  auto h = H.mutable_unchecked<2>();
  for (py::ssize_t b = 0; b < B; ++b)
    for (py::ssize_t r = 0; r < n; ++r)
      for (py::ssize_t c = 0; c < n; ++c)
        h(ne.block_row[b] * n + r, ne.block_col[b] * n + c) = ne.blocks[(b * n + r) * n + c];
  py::dict d;
  d["H"] = H;
  d["g"] = vector_array(ne.g);
  d["blocks"] = blocks;
  d["block_rows"] = vector_array(ne.block_row);
  d["block_cols"] = vector_array(ne.block_col);
  return d;
}

py::dict energy_dict(const EnergyTerms& e) {
  py::dict d;
  for (int i = 0; i < kTermCount; ++i) d[kTermNames[i]] = e.term[i];
  d["E"] = e.total();
  return d;
}

// ---- Model ----

struct PyModel {
  std::shared_ptr<const Model> model;
  std::string path, identity;
};

PyModel load(const std::string& path) {
  auto m = load_model(path);
  if (!m) raise(m.error());
  return {std::make_shared<const Model>(std::move(*m)), path, model_identity(path)};
}

// ---- Editor ----

class PyEditor {
 public:
  PyEditor(const PyModel& m, uint64_t seed, const std::string& backend, const std::string& device, bool validation,
           bool fallback)
      : editor_(std::make_unique<Editor>(*m.model, seed)), model_path_(m.path), model_id_(m.identity) {
    auto b = make_solver_backend(editor_->model(), backend, device, validation);
    if (!b) throw py::value_error(b.error());
    backend_ = std::move(*b);
    if (!backend_.fallback_note.empty()) {
      if (!fallback) raise(backend_.fallback_note);
      if (PyErr_WarnEx(PyExc_RuntimeWarning, backend_.fallback_note.c_str(), 1) < 0) throw py::error_already_set();
    }
    editor_->set_solver(backend_.solver.get());
  }

  const Editor& editor() const { return *editor_; }
  const SolverBackend& backend() const { return backend_; }
  const std::string& model_path() const { return model_path_; }

  py::dict apply(py::handle op, const std::string& gesture) {
    const EditOp o = read_op(op, editor_->model());
    const Gesture g = parse_gesture(gesture);
    return report(take(editor_->apply(o, g)));
  }

  py::list run(py::handle ops) {
    std::vector<EditOp> list;
    for (py::handle op : ops) list.push_back(read_op(op, editor_->model(), "op " + std::to_string(list.size())));
    return reports(list);
  }

  py::list run_script(const std::string& path) { return reports(take(read_script(path, editor_->model()))); }

  void reset(std::optional<uint64_t> seed) { check(editor_->reset(seed.value_or(editor_->seed()))); }

  void save_session(const std::string& path) const {
    check(write_session(path, session_of(*editor_, model_id_, backend_.name)));
  }

  py::dict open_session(const std::string& path) {
    const Session s = take(read_session(path, editor_->model(), model_id_));
    check(facesculpt::open_session(editor_.get(), s));  // a failed replay leaves the work as it was
    py::dict d;
    d["ops"] = s.ops.size();
    d["backend"] = s.backend;
    d["exact"] = !s.face.empty() && face_hash(editor_->face()) == s.face;
    return d;
  }

  void export_head(const std::string& path) const {
    check(export_editor(path, *editor_, session_of(*editor_, model_id_, backend_.name)));
  }

  py::list log() const {
    py::list l;
    for (const EditOp& op : editor_->log()) l.append(from_json(edit_op_to_json(op)));
    return l;
  }

  py::dict constraints() const {
    const ConstraintSet c = editor_->constraints();
    py::dict pos, proj, w, d;
    std::vector<int> pv, qv, qm;
    std::vector<double> pw, qw;
    std::vector<Vec3> pt;
    Eigen::MatrixXd qt(c.projections.size(), 2);
    for (const PositionTarget& p : c.positions) pv.push_back(p.vertex), pw.push_back(p.weight), pt.push_back(p.target);
    for (size_t i = 0; i < c.projections.size(); ++i) {
      qv.push_back(c.projections[i].vertex);
      qw.push_back(c.projections[i].weight);
      qm.push_back(c.projections[i].mirrored ? 1 : 0);
      qt.row(i) = c.projections[i].target.transpose();
    }
    pos["vertex"] = vector_array(pv);
    pos["target"] = points(pt);
    pos["weight"] = vector_array(pw);
    proj["vertex"] = vector_array(qv);
    proj["target"] = matrix(qt);
    proj["weight"] = vector_array(qw);
    proj["mirrored"] = vector_array(qm);
    w["E_P"] = c.weights.position;
    w["E_M"] = c.weights.projection;
    w["E_O"] = c.weights.overlap;
    w["E_A"] = c.weights.anatomy;
    w["E_T"] = c.weights.tikhonov;
    d["positions"] = pos;
    d["projections"] = proj;
    d["view_projection"] = matrix(c.view_projection);
    d["weights"] = w;
    d["anatomy_scale"] = vector_array(c.anatomy_scale);
    return d;
  }

  // The validation hooks: at the editor's parameters, or at `params` if given.
  std::vector<PatchParams> at(const std::optional<py::dict>& params) const {
    return params ? params_from(*params, editor_->model()) : editor_->params();
  }

  py::dict energy_terms(const std::optional<py::dict>& params) const {
    const ConstraintSet c = editor_->constraints();
    const AlmProblem problem(editor_->model(), editor_->bones(), c);
    return energy_dict(python::energy_terms(problem, at(params)));
  }

  py::dict jacobian(const std::optional<py::dict>& params, bool dense) const {
    const ConstraintSet c = editor_->constraints();
    const AlmProblem problem(editor_->model(), editor_->bones(), c);
    const Linearization L = linearize(problem, at(params));
    py::dict d;
    d["shape"] = py::make_tuple(L.rows, L.cols);
    d["r"] = vector_array(L.r);
    d["term"] = vector_array(L.term);
    if (dense) {
      auto J = array({L.rows, L.cols});
      std::fill(J.mutable_data(), J.mutable_data() + J.size(), 0.0);
      auto j = J.mutable_unchecked<2>();
      for (size_t e = 0; e < L.value.size(); ++e) j(L.row[e], L.col[e]) += L.value[e];
      d["J"] = J;
    } else {
      d["rows"] = vector_array(L.row);
      d["cols"] = vector_array(L.col);
      d["values"] = vector_array(L.value);
    }
    return d;
  }

  py::dict normal_equations(const std::optional<py::dict>& params) const {
    const ConstraintSet c = editor_->constraints();
    const AlmProblem problem(editor_->model(), editor_->bones(), c);
    return normal_equations_dict(cpu_normal_equations(editor_->model(), problem, at(params)));
  }

  VulkanSolver* device(const char* what) const {
    if (!backend_.vulkan) raise(std::string(what) + ": the backend is " + backend_.name + ", not vulkan");
    if (editor_->in_gesture()) raise(std::string(what) + ": not during a gesture (its frames are on the device)");
    return backend_.vulkan;
  }

  py::dict device_normal_equations(const std::optional<py::dict>& params) const {
    VulkanSolver* s = device("device_normal_equations");
    return normal_equations_dict(
        take(python::device_normal_equations(s, editor_->bones(), editor_->constraints(), at(params))));
  }

  double device_energy(const std::optional<py::dict>& params) const {
    VulkanSolver* s = device("device_energy");
    return take(python::device_energy(s, editor_->bones(), editor_->constraints(), at(params)));
  }

  int validation_messages() const {
#if FACESCULPT_HAVE_VULKAN
    return backend_.context ? backend_.context->validation_messages() : 0;
#else
    return 0;
#endif
  }
  std::string last_validation_message() const {
#if FACESCULPT_HAVE_VULKAN
    return backend_.context ? backend_.context->last_validation_message() : "";
#else
    return "";
#endif
  }

 private:
  py::list reports(const std::vector<EditOp>& ops) {
    std::vector<OpReport> reps;
    const Status st = replay(editor_.get(), ops, &reps);
    if (!st) raise(st.error());
    py::list l;
    for (const OpReport& r : reps) l.append(report(r));
    return l;
  }

  // Declared first, destroyed last: the backend's solver holds the editor's model.
  std::unique_ptr<Editor> editor_;
  SolverBackend backend_;
  std::string model_path_, model_id_;
};

}  // namespace
}  // namespace facesculpt::python

PYBIND11_MODULE(facesculpt, m) {
  using namespace facesculpt;
  using namespace facesculpt::python;
  m.doc() =
      "facesculpt: interactive face sculpting (anatomical local model, Gauss-Newton solve) on the CPU reference or "
      "Vulkan compute. See docs/python.md.";
  m.attr("__version__") = FACESCULPT_VERSION;
  m.attr("has_vulkan") = bool(FACESCULPT_HAVE_VULKAN);
  m.attr("TERMS") = py::make_tuple(kTermNames[0], kTermNames[1], kTermNames[2], kTermNames[3], kTermNames[4]);
  // A new reference kept for the life of the process, as the module's other types are.
  g_error = PyErr_NewExceptionWithDoc("facesculpt.Error",
                                      "What the library refuses or fails at: files, solves, gestures, devices.",
                                      PyExc_RuntimeError, nullptr);
  if (!g_error) throw py::error_already_set();
  m.attr("Error") = py::handle(g_error);

  py::class_<PyModel>(m, "Model", "A loaded model file (.fsm), read-only. Arrays are float64 copies.")
      .def_property_readonly("path", [](const PyModel& p) { return p.path; })
      .def_property_readonly(
          "identity", [](const PyModel& p) { return p.identity; }, "FNV-1a 64 hash of the file, as sessions record it")
      .def_property_readonly("vertex_count", [](const PyModel& p) { return p.model->mean_face.size(); })
      .def_property_readonly("patch_count", [](const PyModel& p) { return p.model->patches.size(); })
      .def_property_readonly(
          "modes", [](const PyModel& p) { return p.model->modes; }, "M, PCA modes per patch")
      .def_property_readonly(
          "block_size", [](const PyModel& p) { return 6 + p.model->modes; },
          "N = 6 + M unknowns per patch: (d theta, d t, d alpha)")
      .def_property_readonly(
          "sample_count", [](const PyModel& p) { return p.model->samples.size(); }, "anatomical samples (E_A)")
      .def_property_readonly(
          "sample_vertices", [](const PyModel& p) { return per_sample(*p.model, &AnatomicalSample::vertex); },
          "(S,) int32: the face vertex of each anatomical sample (one per patch that holds it)")
      .def_property_readonly(
          "sample_weights", [](const PyModel& p) { return per_sample(*p.model, &AnatomicalSample::weight); },
          "(S,): each sample's a_j, the skin area it stands for in units of unit_area "
          "(docs/design.md#anatomy-weight)")
      .def_property_readonly(
          "unit_area", [](const PyModel&) { return kAnatomyUnitArea; }, "A_0 (mm^2), the unit of sample_weights")
      .def_property_readonly(
          "variance",
          [](const PyModel& p) {
            const Model& md = *p.model;
            Eigen::MatrixXd v(md.patches.size(), md.modes);
            for (size_t k = 0; k < md.patches.size(); ++k) v.row(k) = md.patches[k].variance.transpose();
            return matrix(v);
          },
          "(K, M): each patch mode's variance over the corpus (mm^2)")
      .def_property_readonly(
          "landmarks", [](const PyModel& p) { return p.model->landmarks; }, "name -> vertex")
      .def_property_readonly(
          "mean_face", [](const PyModel& p) { return points(p.model->mean_face); }, "(V, 3) mm")
      .def_property_readonly(
          "faces", [](const PyModel& p) { return p.model->faces; }, "the polygons (quads), lists of vertex indices")
      .def_property_readonly(
          "triangles",
          [](const PyModel& p) {
            const auto T = triangulate(p.model->faces);
            py::array_t<int32_t> a({py::ssize_t(T.size()), py::ssize_t(3)});
            auto t = a.mutable_unchecked<2>();
            for (size_t i = 0; i < T.size(); ++i) t(i, 0) = T[i].a, t(i, 1) = T[i].b, t(i, 2) = T[i].c;
            return a;
          },
          "(T, 3) int32, the polygons fan-triangulated")
      .def_property_readonly(
          "mirror", [](const PyModel& p) { return vector_array(p.model->mirror); },
          "(V,) int32: the vertex at each vertex's mirror position")
      .def_property_readonly(
          "semantics",
          [](const PyModel& p) {
            std::vector<std::string> names;
            for (const auto& s : p.model->semantics) names.push_back(s.name);
            return names;
          },
          "the semantic features (age, bmi, gender, ...)")
      .def_property_readonly(
          "semantic_ranges",
          [](const PyModel& p) {
            py::dict d;
            for (const auto& s : p.model->semantics) d[py::str(s.name)] = py::make_tuple(s.lo, s.hi, s.unit);
            return d;
          },
          "feature -> (lo, hi, unit): the corpus' range")
      .def_property_readonly(
          "bone_modes",
          [](const PyModel& p) {
            py::dict d;
            d["skull"] = p.model->skull.variance.size();
            d["jaw"] = p.model->jaw.variance.size();
            return d;
          },
          "PCA modes per bone, for the bone op")
      .def("__repr__", [](const PyModel& p) {
        return "<facesculpt.Model " + p.path + ": " + std::to_string(p.model->mean_face.size()) + " vertices, " +
               std::to_string(p.model->patches.size()) + " patches x " + std::to_string(p.model->modes) + " modes>";
      });

  m.def("load_model", &load, py::arg("path"),
        "Loads a model file (.fsm); raises facesculpt.Error naming what is wrong.");

  py::class_<PyEditor>(m, "Editor",
                       "The sculpting core over its own copy of a model, solving on the cpu reference or vulkan.\n"
                       "Editor(model, seed=1, backend='cpu', device='', validation=False, fallback=True): backend\n"
                       "'vulkan' falls back to the cpu (with a RuntimeWarning) when no device takes it, unless\n"
                       "fallback=False, which raises facesculpt.Error instead; validation turns the Khronos layer on.")
      .def(py::init<const PyModel&, uint64_t, const std::string&, const std::string&, bool, bool>(), py::arg("model"),
           py::arg("seed") = 1, py::arg("backend") = "cpu", py::arg("device") = "", py::arg("validation") = false,
           py::arg("fallback") = true)
      .def_property_readonly(
          "backend", [](const PyEditor& e) { return std::string(e.editor().solver()->name()); },
          "'cpu' or 'vulkan': where the next op solves ('cpu' once a lost device sent the editor there)")
      .def_property_readonly(
          "backend_description", [](const PyEditor& e) { return e.backend().description; },
          "'cpu', or 'vulkan (DEVICE NAME)'")
      .def_property_readonly(
          "fallback_note",
          [](const PyEditor& e) {
            return e.backend().fallback_note.empty() ? e.editor().backend_note() : e.backend().fallback_note;
          },
          "why vulkan was asked for and not used, or why the editor left its device; empty otherwise")
      .def_property_readonly("validation_messages", &PyEditor::validation_messages,
                             "messages of the Vulkan validation layer so far (0 without it)")
      .def_property_readonly("last_validation_message", &PyEditor::last_validation_message)
      .def_property_readonly("model_path", &PyEditor::model_path)
      .def_property_readonly("seed", [](const PyEditor& e) { return e.editor().seed(); })
      .def_property_readonly("mode", [](const PyEditor& e) { return std::string(mode_name(e.editor().mode())); })
      .def_property_readonly("symmetry", [](const PyEditor& e) { return e.editor().symmetry(); })
      .def_property_readonly("bones_follow", [](const PyEditor& e) { return e.editor().bones_follow(); })
      .def_property_readonly("undo_depth", [](const PyEditor& e) { return e.editor().undo_depth(); })
      .def_property_readonly("redo_depth", [](const PyEditor& e) { return e.editor().redo_depth(); })
      .def_property_readonly("in_gesture", [](const PyEditor& e) { return e.editor().in_gesture(); })
      .def("apply", &PyEditor::apply, py::arg("op"), py::arg("gesture") = "whole",
           "Applies one op (a dict or JSON string, docs/script.md) whole or as a gesture's 'begin', 'move' or 'end'.\n"
           "Returns its report: op, solved, solve_ms, gn_iterations, pcg_iterations, energy_before, energy_after,\n"
           "h2d_bytes, d2h_bytes. A malformed op raises ValueError ('op (drag): ...'), a refused or failed one\n"
           "facesculpt.Error; either way nothing changes.")
      .def("run", &PyEditor::run, py::arg("ops"),
           "Applies a list of ops, each whole, in order (all read first); returns their reports.")
      .def("run_script", &PyEditor::run_script, py::arg("path"),
           "Applies a sculpt script file {\"version\": 1, \"ops\": [...]}.")
      .def("reset", &PyEditor::reset, py::arg("seed") = py::none(),
           "Back to the model's mean face: no history, no log (the seed kept unless given).")
      .def(
          "face", [](const PyEditor& e) { return points(e.editor().face()); }, "(V, 3): the blended face, mm")
      .def(
          "expressions",
          [](const PyEditor& e) {
            auto shapes = expression_morphs(e.editor().model(), e.editor().face());
            if (!shapes) raise(shapes.error());
            py::dict out;
            for (const FaceMorph& f : *shapes) out[py::str(f.name)] = points(f.delta);
            return out;
          },
          "{ARKit name: (V, 3)}: each expression carried onto the face now, offsets at weight 1 (mm); the face is "
          "unchanged")
      .def(
          "character",
          [](const PyEditor& e) {
            auto body = exported_body(e.editor(), exported_head(e.editor()));
            if (!body) raise(body.error());
            const std::vector<Triangle> T = triangulate(body->topology.F);
            const py::ssize_t nv = py::ssize_t(body->V.size());
            py::array_t<uint32_t> tri({py::ssize_t(T.size()), py::ssize_t(3)});
            py::array_t<uint16_t> joints({nv, py::ssize_t(4)});
            py::array_t<float> weights({nv, py::ssize_t(4)});
            auto t = tri.mutable_unchecked<2>();
            for (size_t k = 0; k < T.size(); ++k) t(k, 0) = T[k].a, t(k, 1) = T[k].b, t(k, 2) = T[k].c;
            auto j = joints.mutable_unchecked<2>();
            auto w = weights.mutable_unchecked<2>();
            for (py::ssize_t v = 0; v < nv; ++v)
              for (int k = 0; k < 4; ++k) j(v, k) = uint16_t(body->skin.joint[v][k]), w(v, k) = body->skin.weight[v][k];
            py::list names;
            for (const std::string& n : body->bone_names) names.append(n);
            py::dict d;
            d["positions"] = points(body->V);
            d["triangles"] = tri;
            d["joints"] = joints;
            d["weights"] = weights;
            d["bones"] = names;
            d["parents"] = vector_array(body->bone_parent);
            d["heads"] = points(body->bone_head);
            return d;
          },
          "The whole character now (docs/design.md#character): {'positions': (C, 3) mm, the face's V first;\n"
          "'triangles': (T, 3); 'joints', 'weights': (C, 4) bone indices and weights summing to 1; 'bones': names;\n"
          "'parents': (B,) (-1 the root); 'heads': (B, 3) bind positions (the inverse bind matrix translates by "
          "-head)}")
      .def(
          "params", [](const PyEditor& e) { return params_dict(e.editor().params(), e.editor().model().modes); },
          "{'R': (K, 3, 3), 't': (K, 3), 'alpha': (K, M)}: per patch x = R (U + D alpha) + t")
      .def(
          "bones",
          [](const PyEditor& e) {
            py::dict d;
            d["skull"] = points(e.editor().bones().skull);
            d["jaw"] = points(e.editor().bones().jaw);
            return d;
          },
          "{'skull': (S, 3), 'jaw': (J, 3)}: the current bones")
      .def("constraints", &PyEditor::constraints,
           "The current mode's constraints: positions {vertex, target (P, 3), weight}, projections {vertex,\n"
           "target (Q, 2), weight, mirrored (1: the vertex's mirror image is projected)}, view_projection (4, 4), "
           "weights {E_P, E_M, E_O, E_A, E_T}, anatomy_scale.")
      .def("log", &PyEditor::log, "Every op applied so far (undo and redo included), as JSON dicts.")
      .def("save_session", &PyEditor::save_session, py::arg("path"))
      .def("open_session", &PyEditor::open_session, py::arg("path"),
           "Resets to the session's seed and replays its ops; returns {ops, backend, exact} (exact: the face\n"
           "is the saved one bit for bit).")
      .def("export", &PyEditor::export_head, py::arg("path"),
           "Writes the sculpt: .gltf/.glb the whole character (body, skeleton, eyes), .obj the face, skull and jaw.")
      .def("energy_terms", &PyEditor::energy_terms, py::arg("params") = py::none(),
           "The CPU reference's energy per term at the editor's parameters (or `params`, as params() gives\n"
           "them): {E_P, E_M, E_O, E_A, E_T, E}.")
      .def("jacobian", &PyEditor::jacobian, py::arg("params") = py::none(), py::arg("dense") = false,
           "The CPU reference's J and r: {shape: (R, K N), r: (R,), term: (R,) int8 index into TERMS, and rows,\n"
           "cols, values (COO, int64/int64/float64) or, with dense=True, J: (R, K N)}. Column k N + j: patch k's\n"
           "(d theta, d t, d alpha)[j].")
      .def("normal_equations", &PyEditor::normal_equations, py::arg("params") = py::none(),
           "The CPU reference's H = J^T J and g = J^T r: {H: (K N, K N), g: (K N,), blocks: (B, N, N),\n"
           "block_rows: (B,), block_cols: (B,)}.")
      .def("device_normal_equations", &PyEditor::device_normal_equations, py::arg("params") = py::none(),
           "The Vulkan device's H and g (float32, widened), as normal_equations(); the device's parameters become\n"
           "the ones evaluated. Raises facesculpt.Error on the cpu backend or during a gesture.")
      .def("device_energy", &PyEditor::device_energy, py::arg("params") = py::none(),
           "The Vulkan device's energy E (float32) at the editor's parameters (or `params`).")
      .def("__repr__", [](const PyEditor& e) {
        return "<facesculpt.Editor " + e.model_path() + " on " + e.backend().description + ", " +
               mode_name(e.editor().mode()) + " mode, " + std::to_string(e.editor().log().size()) + " ops>";
      });
}
