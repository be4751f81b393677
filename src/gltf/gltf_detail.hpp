// Pieces shared by the glTF writers (write_gltf_skin, write_gltf_rig): the influence
// quantisation, base64 and the GLB container. Internal to src/gltf.
#pragma once

#include <string>
#include <vector>

namespace bbw::gltf_detail {

// Per vertex: the k truncated weights w (summing to about 1, zeros allowed) scaled to
// `scale` (255 or 65535) and rounded by largest remainder (floors, then +1 to the largest
// fractional parts, ties to the earlier slot), so the integers q (k entries) sum exactly to
// `scale`. Returns the largest |w / sum(w) - q / scale|.
double quantise_row(const double* w, int k, int scale, std::vector<int>& q);

std::string base64(const std::vector<unsigned char>& b);

// GLB: 12-byte header, JSON chunk (space padded), BIN chunk (zero padded; none when bin is
// empty). Throws ResourceLimit past 4 GiB.
std::string glb(std::string js, const std::vector<unsigned char>& bin);

}  // namespace bbw::gltf_detail
