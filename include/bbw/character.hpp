// Characters: assembled triangle surfaces ("parts": body, eyes, teeth, clothes, hair
// cards) and a skeleton, to weights at every surface vertex. One code path for `bbw rig`,
// `bbw weights SURFACE SKELETON`, the Python module and the Blender add-on.
//
// What artists ship is adapted, never refused, and every adaptation is reported: parts
// with flipped or inconsistent faces, parts that float or overlap, joints and bones partly
// outside the skin, duplicate vertices, degenerate faces, holes. With `strict` each
// adaptation is an InvalidInput instead.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bbw/boundary_conditions.hpp"
#include "bbw/handles.hpp"
#include "bbw/mesh.hpp"
#include "bbw/meshing.hpp"
#include "bbw/weights.hpp"

namespace bbw {

// One triangle surface of the character, in the skeleton's space.
//   V  #V by 3 positions, F  #F by 3 indices into V (any orientation, open or closed)
struct SurfacePart {
  std::string name;  // for messages and the report, e.g. "mesh 'Hat' primitive 0"
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
};

struct CharacterOptions {
  // Domain resolution (target_elements, max_volume), progress, cancellation. The domain is
  // always graded (MeshingOptions::graded); without a size (both 0) its vertex count
  // follows the parts' (docs/characters.md).
  MeshingOptions meshing;
  BbwOptions solve;  // solver settings (normalisation, accuracy, threads, limits)
  // Optional grouping of the handles' weight functions (#H.num_weights() entries in
  // [0, G)): the functions of one group are solved as one weight function whose boundary
  // conditions are the union of theirs (e.g. a glTF joint with several child segments).
  // Empty: every weight function is its own group (G = H.num_weights()).
  Eigen::VectorXi groups;
  bool strict = false;  // every adaptation below becomes an InvalidInput naming it
  // A part no bone reaches whose gap to the bound solid is at most this (model units) is
  // joined to it by a band of the domain ("bridged_part"); farther parts inherit the
  // weights of the nearest bound point ("inherited_part"). 0: never bridge (every such part
  // inherits); kBridgeDefault (any negative value, the default): 2% of the parts'
  // bounding-box diagonal. Every front end (bbw weights, bbw rig, the viewer, Python, the
  // Blender add-on) uses this default.
  static constexpr double kBridgeDefault = -1.0;
  double bridge_distance = kBridgeDefault;
};

// One change made to the input so it could be bound, in words a user understands.
struct Adaptation {
  // One of: "flipped_part", "inconsistent_orientation", "overlapping_parts",
  // "bridged_part" (no bone reaches it, its gap is within bridge_distance: joined to the
  // bound solid), "inherited_part" (no bone reaches it and it is farther: each vertex
  // takes the weights of the nearest point of the bound solid), "dropped_component",
  // "joint_clipped", "bone_clipped", "unbound_handle" (a bone with no point inside the
  // character, a point handle farther than 5% of its size outside: an IK target, a root
  // below the feet, a control; not bound, its weight function 0 unless its group has other
  // handles), "repeated_handle" (the same segment as an earlier bone, or a point on
  // another handle: not bound), "duplicate_vertices", "degenerate_faces", "duplicate_faces",
  // "open_part", "nonmanifold_edges", "self_intersection", "loose_vertices" (docs/characters.md).
  std::string kind;
  std::string message;  // e.g. "part 'eye_L' (482 vertices) touches no bone: joined ..."
};

struct CharacterTimings {  // wall seconds per stage
  double domain = 0.0;     // surface repair, solid, tetrahedralisation
  double boundary = 0.0;   // handles clipped and matched to the domain
  double solve = 0.0;      // bbw()
  double embed = 0.0;      // surface vertices located in the domain, weights interpolated
  double total = 0.0;
};

// How much of the domain lies in one part: its tets whose centroid is inside the part's
// solid (a tet in overlapping parts counts for each), their vertices and mean edge.
struct PartDomain {
  long vertices = 0, tets = 0;
  double mean_edge = 0.0;  // 0 when no tet is inside (an open sheet, an inherited part)
};

struct CharacterWeights {
  std::vector<Eigen::MatrixXd> W;  // per part: #V_part by G, in [0, 1], rows summing to 1
  std::vector<Adaptation> adaptations;
  MeshedDomain domain;    // the domain solved on and the handles as constrained (clipped)
  BoundaryConditions bc;  // on domain.domain: #b constrained vertices, #b by G values
  BbwResult result;       // the solve on the domain (status, certificate, per-handle report)
  CharacterTimings timings;
  std::vector<PartDomain> part_domain;  // per part
};

// Weights for every vertex of every part. A weight function with no bound handle
// ("unbound_handle", "repeated_handle") is a zero column of W (and of bc and result.W). Throws
// InvalidInput when no handle lies inside any part, or (with strict) naming the first
// adaptation; Cancelled when a progress callback returns false. A solve that does not
// certify is returned with its status (result.ok() false), not thrown.
CharacterWeights character_weights(const std::vector<SurfacePart>& parts, const Handles& H,
                                   const CharacterOptions& opt = {});

}  // namespace bbw
