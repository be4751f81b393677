// Rigged glTF in, rigged glTF out (include/bbw/gltf_rig.hpp): the pieces (read_gltf_rig,
// write_gltf_rig, gltf_skinning_transforms) and the whole of `bbw rig` as one call.
#include "bbw/gltf_rig.hpp"

#include <optional>

#include "bbw/examples.hpp"
#include "bbw/meshing.hpp"
#include "common.hpp"

#ifdef BBW_PY_CHARACTER
#include "bbw/character.hpp"
#endif

namespace bbw::py_bind {

BbwOptions solver_options(const py::dict& kw);
MeshingOptions meshing_options(const py::dict& kw);
py::dict meshing_report_dict(const MeshingReport& r);
#ifdef BBW_PY_CHARACTER
void add_character_weights(py::dict& d, CharacterWeights& cw, const BbwOptions& solve,
                           std::vector<std::string> names);
#endif

namespace {

GltfWeightType weight_type_from_bits(int bits) {
  if (bits != 8 && bits != 16) throw InvalidInput("weight_bits must be 8 or 16");
  return bits == 8 ? GltfWeightType::u8 : GltfWeightType::u16;
}
int bits_of(GltfWeightType t) {
  return t == GltfWeightType::u8 ? 8 : 16;
}

py::list joints_list(const GltfRig& rig) {
  py::list js;
  for (const GltfJoint& j : rig.joints) {
    py::dict d;
    d["name"] = j.name;
    d["node"] = j.node;
    d["parent"] = j.parent;
    d["binding"] = std::string(to_string(j.binding));
    d["weight_function"] = j.group;
    d["head"] = Eigen::Vector3d(j.head);
    d["bind"] = Eigen::Matrix4d(j.bind);
    js.append(d);
  }
  return js;
}

py::list parts_list(const GltfRig& rig) {
  py::list ps;
  for (const GltfPart& p : rig.parts) {
    py::dict d;
    d["name"] = p.name;
    d["skin"] = p.skin;
    d["position_accessor"] = p.position_accessor;
    d["primitives"] = p.primitives;
    d["V"] = p.V;
    d["F"] = p.F;
    d["J"] = p.J;
    d["W"] = p.W;
    ps.append(d);
  }
  return ps;
}

py::dict write_report_dict(const GltfRigWriteReport& r) {
  py::dict d;
  d["parts"] = r.parts;
  d["vertices"] = r.vertices;
  d["influence_sets"] = r.influence_sets;
  d["max_deviation"] = r.max_deviation;
  d["max_quantisation"] = r.max_quantisation;
  d["notes"] = r.notes;
  d["files"] = r.files;
  return d;
}

// Joint rotations as {joint: (x, y, z, w)} (joint: an index into rig.joints or a name) or
// a sequence of (joint, quaternion) pairs.
std::vector<std::pair<int, Eigen::Quaterniond>> rotations_from(const GltfRig& rig,
                                                               const py::object& rot) {
  auto joint_index = [&](py::handle k) -> int {
    if (py::isinstance<py::str>(k)) {
      const std::string n = k.cast<std::string>();
      for (size_t j = 0; j < rig.joints.size(); ++j)
        if (rig.joints[j].name == n) return static_cast<int>(j);
      throw InvalidInput(rig.path + ": no joint named '" + n + "'");
    }
    const long j = k.cast<long>();
    if (j < 0 || j >= static_cast<long>(rig.joints.size()))
      throw InvalidInput(rig.path + ": joint " + std::to_string(j) + " out of range (" +
                         std::to_string(rig.joints.size()) + " joints)");
    return static_cast<int>(j);
  };
  auto quat = [](py::handle q) {
    const std::vector<double> v = q.cast<std::vector<double>>();
    if (v.size() != 4) throw InvalidInput("rotations: expected quaternions (x, y, z, w)");
    return Eigen::Quaterniond(v[3], v[0], v[1], v[2]).normalized();
  };
  std::vector<std::pair<int, Eigen::Quaterniond>> out;
  if (rot.is_none()) return out;
  if (py::isinstance<py::dict>(rot)) {
    for (auto item : py::reinterpret_borrow<py::dict>(rot))
      out.emplace_back(joint_index(item.first), quat(item.second));
  } else {
    for (py::handle p : py::reinterpret_borrow<py::sequence>(rot)) {
      py::sequence t = py::reinterpret_borrow<py::sequence>(p);
      if (t.size() != 2) throw py::type_error("rotations: expected (joint, (x, y, z, w)) pairs");
      out.emplace_back(joint_index(t[0]), quat(t[1]));
    }
  }
  return out;
}

}  // namespace

// The keywords of write_gltf_rig / rig() with their defaults (GltfRigWriteOptions).
py::dict default_rig_options() {
  const GltfRigWriteOptions w;
  py::dict o;
  o["influences"] = w.influences;
  o["weight_bits"] = bits_of(w.weight_type);
  return o;
}

void bind_rig(py::module_& m) {
  using namespace pybind11::literals;

  py::class_<GltfRig>(m, "GltfRig", R"(A rigged glTF read as a character (read_gltf_rig).
  path         the file read
  joints       list of dicts: name, node, parent (index into joints, -1 for a root),
               binding ('segments' | 'continuation' | 'point' | 'excluded'),
               weight_function (its column of the weights, -1: weight 0), head (3,), bind (4, 4)
  parts        list of dicts: name, skin, position_accessor, primitives [(mesh, primitive)],
               V (#V, 3) bind-pose positions, F (#F, 3), J (#V, 4s) the input's joint
               indices (-1: none), W (#V, 4s) its weights
  handles      the bound joints' handles (Handles); groups (#handles.num_weights,) the
               weight function of each; group_joint (#G,) the joint of each weight function
  notes        what the joint mapping decided, in words
Weights are computed in the bind pose, in the space the inverse bind matrices define
(include/bbw/gltf_rig.hpp, docs/gltf-rig.md).)")
      .def_readonly("path", &GltfRig::path)
      .def_property_readonly("joints", &joints_list)
      .def_property_readonly("parts", &parts_list)
      .def_readonly("handles", &GltfRig::handles)
      .def_readonly("groups", &GltfRig::groups)
      .def_readonly("group_joint", &GltfRig::group_joint)
      .def_readonly("notes", &GltfRig::notes)
      .def(
          "surface_parts",
          [](const GltfRig& rig) {
            py::list out;
            for (SurfacePart& p : rig.surface_parts())
              out.append(py::make_tuple(p.name, std::move(p.V), std::move(p.F)));
            return out;
          },
          "The parts as character_weights takes them: [(name, V, F)].")
      .def("__repr__", [](const GltfRig& rig) {
        long nv = 0;
        for (const GltfPart& p : rig.parts) nv += p.V.rows();
        return "<bbw.GltfRig " + rig.path + ": " + std::to_string(rig.parts.size()) + " parts, " +
               std::to_string(nv) + " vertices, " + std::to_string(rig.joints.size()) +
               " joints, " + std::to_string(rig.group_joint.size()) + " weight functions>";
      });

  m.def("default_rig_options", &default_rig_options,
        "The writing keywords of write_gltf_rig() and rig() and their defaults "
        "(bbw::GltfRigWriteOptions).");

  m.def(
      "read_gltf_rig",
      [](const std::string& path, const std::vector<std::string>& exclude_joints) {
        GltfRigOptions o;
        o.exclude_joints = exclude_joints;
        py::gil_scoped_release nogil;
        return read_gltf_rig(path, o);
      },
      "path"_a, "exclude_joints"_a = GltfRigOptions{}.exclude_joints,
      "Reads a .glb / .gltf with a skin as a character (GltfRig). exclude_joints: names or "
      "glob patterns ('IK_*') of joints that must not deform. Raises ParseError for a "
      "malformed or missing file, InvalidInput for a file without a skinned mesh (the "
      "messages name the file).");

  m.def(
      "write_gltf_rig",
      [](const std::string& path, const GltfRig& rig, const std::vector<Eigen::MatrixXd>& W,
         int influences, int weight_bits) {
        GltfRigWriteOptions o;
        o.influences = influences;
        o.weight_type = weight_type_from_bits(weight_bits);
        GltfRigWriteReport r;
        {
          py::gil_scoped_release nogil;
          r = write_gltf_rig(path, rig, W, o);
        }
        return write_report_dict(r);
      },
      "path"_a, "rig"_a, "W"_a, "influences"_a = GltfRigWriteOptions{}.influences,
      "weight_bits"_a = bits_of(GltfRigWriteOptions{}.weight_type),
      "Writes rig's asset to path (.glb / .gltf, atomically) with each part's influences "
      "replaced by W[part] (#V_part, #G); everything else is kept. Returns what was written.");

  m.def(
      "gltf_skinning_transforms",
      [](const GltfRig& rig, const py::object& rotations) {
        return pose_to_array(gltf_skinning_transforms(rig, rotations_from(rig, rotations)));
      },
      "rig"_a, "rotations"_a = py::none(),
      "The skinning transform G_j IBM_j of every joint (#joints, 4, 4) when the joints given "
      "in rotations ({joint index or name: (x, y, z, w)}) take that local rotation and every "
      "other node its rest TRS from the file: what a glTF viewer applies to bind-pose "
      "vertices.");

  m.def(
      "make_character",
      [](double spacing) {
        Character ch;
        {
          py::gil_scoped_release nogil;
          ch = make_character(spacing);
        }
        py::dict d;
        d["joint_names"] = ch.joint_names;
        d["joint_parent"] = ch.joint_parent;
        d["joint_heads"] = std::move(ch.joint_heads);
        py::list parts;
        for (CharacterPart& p : ch.parts) {
          py::dict e;
          e["name"] = p.name;
          e["material"] = p.material;
          e["V"] = std::move(p.V);
          e["UV"] = std::move(p.UV);
          e["F"] = std::move(p.F);
          e["indexed"] = p.indexed;
          parts.append(e);
        }
        d["parts"] = parts;
        return d;
      },
      "spacing"_a = 0.0095,
      "The procedural test character (include/bbw/examples.hpp: a messy humanoid, y up, 56 "
      "joints, separate, overlapping, flipped and open parts): a dict with joint_names, "
      "joint_parent, joint_heads (#joints, 3) and parts (name, material, V, UV, F, indexed). "
      "spacing: the body's grid spacing in [0.003, 0.05].");
  m.def(
      "write_character_gltf",
      [](const std::string& path, double spacing, const std::optional<Eigen::MatrixXd>& node) {
        Eigen::Affine3d M = Eigen::Affine3d::Identity();
        if (node) {
          if (node->rows() != 4 || node->cols() != 4)
            throw InvalidInput("mesh_node: expected a 4 x 4 matrix");
          M.matrix() = *node;
        }
        CharacterGltfReport r;
        {
          py::gil_scoped_release nogil;
          r = write_character_gltf(path, make_character(spacing), M);
        }
        py::dict d;
        d["joints"] = r.joints;
        d["parts"] = r.parts;
        d["vertices"] = r.vertices;
        d["triangles"] = r.triangles;
        return d;
      },
      "path"_a, "spacing"_a = 0.0095, "mesh_node"_a = py::none(),
      "Writes the procedural character (make_character(spacing)) as a skinned .glb / .gltf, "
      "as `bbw demo --example character` does; mesh_node (4, 4): the mesh nodes' transform "
      "(the bind pose stays the same). Returns joints, parts, vertices, triangles.");

#ifdef BBW_PY_CHARACTER
  m.def(
      "_rig",
      [](const std::string& input, const std::string& output,
         const std::vector<std::string>& exclude_joints, int influences, int weight_bits,
         bool strict, double bridge_distance, const py::object& progress,
         const py::dict& meshing_kw, const py::dict& solver_kw) {
        GltfRigOptions ro;
        ro.exclude_joints = exclude_joints;
        CharacterOptions co;
        co.meshing = meshing_options(meshing_kw);
        co.solve = solver_options(solver_kw);
        co.strict = strict;
        co.bridge_distance = bridge_distance;
        GltfRigWriteOptions wo;
        wo.influences = influences;
        wo.weight_type = weight_type_from_bits(weight_bits);
        if (influences != 4 && influences != 8) throw InvalidInput("influences must be 4 or 8");
        Progress pr(progress);
        co.meshing.progress = pr.fn();
        co.solve.progress = pr.fn();
        GltfRig rig;
        CharacterWeights cw;
        GltfRigWriteReport wr;
        try {
          py::gil_scoped_release nogil;
          rig = read_gltf_rig(input, ro);
          co.groups = rig.groups;
          try {
            cw = character_weights(rig.surface_parts(), rig.handles, co);
          } catch (const InvalidInput& e) {
            throw InvalidInput(input + ": " + e.what());
          }
          if (cw.result.usable()) wr = write_gltf_rig(output, rig, cw.W, wo);
        } catch (const Cancelled&) {
          pr.rethrow();
          throw;
        }
        pr.rethrow();
        py::dict d;
        d["input"] = input;
        d["output"] = cw.result.usable() ? py::object(py::str(output)) : py::object(py::none());
        d["rig"] = rig;
        std::vector<std::string> names;
        for (int j : rig.group_joint) names.push_back(rig.joints[static_cast<size_t>(j)].name);
        add_character_weights(d, cw, co.solve, std::move(names));
        d["joint_mapping_notes"] = rig.notes;
        d["meshing"] = meshing_report_dict(cw.domain.report);
        d["written"] =
            cw.result.usable() ? py::object(write_report_dict(wr)) : py::object(py::none());
        return d;
      },
      "input"_a, "output"_a, "exclude_joints"_a, "influences"_a, "weight_bits"_a, "strict"_a,
      "bridge_distance"_a, "progress"_a, "meshing"_a, "solver"_a);
#endif
}

}  // namespace bbw::py_bind
