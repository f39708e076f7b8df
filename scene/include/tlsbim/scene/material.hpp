// Surface materials of the simulated scene, stored per triangle as TriangleMesh::materials.
#pragma once

#include <cstdint>

namespace tlsbim::sim {

enum class Material : std::uint8_t {
  plaster = 0, floor, ceiling, paint, wood, metal, fabric, plastic, frame, picture, outdoor, opaque_glass,
  count
};

// Diffuse reflectivity in [0, 1], what the TLS intensity is made of.
float reflectivity(Material m);

inline std::uint8_t id(Material m) { return static_cast<std::uint8_t>(m); }

}  // namespace tlsbim::sim
