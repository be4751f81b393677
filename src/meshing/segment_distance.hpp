// Point-segment distance in the plane, shared by the 2D shape readers and the mesher.
#pragma once

#include <algorithm>
#include <cmath>

namespace bbw::detail {

// Distance from p to the segment a-b (to a when a == b). P: any point type with x and y.
template <class P>
double segment_distance(const P& p, const P& a, const P& b) {
  const double dx = b.x - a.x, dy = b.y - a.y, l2 = dx * dx + dy * dy;
  double t = l2 > 0 ? ((p.x - a.x) * dx + (p.y - a.y) * dy) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(p.x - a.x - t * dx, p.y - a.y - t * dy);
}

}  // namespace bbw::detail
