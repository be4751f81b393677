// Handles written as JSON (docs/handles-json.md): what TGF cannot hold (names, 2D depth
// values, closed and open cages, cage faces, pseudo-edges), readable by read_handles_json.
#pragma once

#include <string>
#include <vector>

#include "bbw/handles.hpp"

namespace bbw {

// Writes H to path as handles JSON (atomically). The file lists explicit points (point
// handles on no cage edge or face), then cages, then skeletons, which is the order the reader
// numbers weight functions in: explicit points in the order of P, each cage's vertices in
// turn (cages by their first vertex in P; a closed polygon from that vertex around, an open
// polyline from one end; a 3D cage with faces in the order of P), bones skeleton by skeleton
// (bones sharing joints; skeletons by their first bone), in the order of BE within each.
// Returns that order: order[k] is the weight function of H that the file's weight k is
// (#W entries; the identity when H already has this layout). Names, depths and positions
// are written as they are; pseudo-edges by the point handles' file indices. Throws
// InvalidInput naming path when a cage's edges branch (a vertex on more than two edges), a
// cage has both edges and faces, or H fails validate_handles.
std::vector<int> write_handles_json(const std::string& path, const Handles& H);

}  // namespace bbw
