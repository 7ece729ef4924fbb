#pragma once
/// JSON forms of the geometry types, one home for every report and estimate:
/// a vector is [x, y, z], a matrix a list of its rows.
#include <nlohmann/json.hpp>

#include "dvlinit/core/geometry.hpp"

namespace dvlinit {

inline nlohmann::ordered_json vec_json(const Vec3& v) { return {v[0], v[1], v[2]}; }

inline nlohmann::ordered_json mat_json(const Mat3& M) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({M(r, 0), M(r, 1), M(r, 2)});
  return rows;
}

}  // namespace dvlinit
