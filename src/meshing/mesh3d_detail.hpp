// mesh_surface_3d with the domain's size field given: the character path builds the field
// first, to clip bones to the skin by the local element size, and meshes with the same one.
#pragma once

#include "bbw/meshing.hpp"
#include "meshing/sizing.hpp"

namespace bbw::detail {

// As bbw::mesh_surface_3d with opt.graded, the sizes from `sizing` (built for this surface
// and these handles, or ones inside the same solid).
MeshedDomain mesh_surface_3d(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Handles& H,
                             const MeshingOptions& opt, const DomainSizing& sizing);

}  // namespace bbw::detail
