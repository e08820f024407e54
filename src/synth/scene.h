#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rgbds::synth {

// Semantic class ids of the synthetic room (0 = void: nothing in the closed room should be void).
enum SemanticClass : std::uint8_t {
  kVoid = 0,
  kFloor = 1,
  kWall = 2,
  kCeiling = 3,
  kTable = 4,
  kBox = 5,  // boxes, cabinets, crates
  kBall = 6,
  kVase = 7,
  kChair = 8,
  kPainting = 9,
  kRug = 10,
};
constexpr int kNumClasses = 11;  // including void

struct ClassInfo {
  std::uint8_t id;
  const char* name;
  std::array<std::uint8_t, 3> rgb;  // palette colour
};
const std::array<ClassInfo, kNumClasses>& SemanticClasses();

// Which procedural texture a surface uses (see texture.h).
enum class Pattern {
  kParquet,
  kWallpaper,
  kCeilingPanels,
  kWood,
  kMetal,
  kCabinet,
  kBall,
  kVase,
  kFabric,
  kPainting,
  kRug,
};

struct Material {
  Pattern pattern = Pattern::kWallpaper;
  Eigen::Array3f base = Eigen::Array3f::Constant(0.6f);    // main albedo
  Eigen::Array3f accent = Eigen::Array3f::Constant(0.3f);  // second albedo of the pattern
  std::uint32_t seed = 0;                                  // texture phase
};

enum class Shape { kBox, kSphere, kCylinder };

// A closed convex object. Boxes and cylinders are defined in their own frame (cylinder axis = z),
// centred at the origin: the object frame is also the texture frame, so textures stick to it.
struct Primitive {
  Shape shape = Shape::kBox;
  std::uint8_t class_id = kVoid;
  Material material;
  Eigen::Matrix3d R_world_obj = Eigen::Matrix3d::Identity();
  Eigen::Vector3d center_world = Eigen::Vector3d::Zero();
  // Box: half sizes; sphere: (radius, radius, radius); cylinder: (radius, radius, half height).
  Eigen::Vector3d half_extents = Eigen::Vector3d::Constant(0.1);

  // Corners of the bounding box in the object frame, mapped to the world.
  std::array<Eigen::Vector3d, 8> WorldCorners() const;
  // Euclidean distance from a world point to the bounding box of WorldCorners() (0 inside).
  double BoundingBoxDistance(const Eigen::Vector3d& p_world) const;
};

// Faces of the room box; the room is seen from inside.
enum RoomFace {
  kRoomFloor = 0,
  kRoomCeiling = 1,
  kRoomWallMinX,
  kRoomWallMaxX,
  kRoomWallMinY,
  kRoomWallMaxY
};
constexpr int kNumRoomFaces = 6;

struct Room {
  Eigen::Vector3d min_corner{-2.5, -2.0, 0.0};  // world frame: z up, floor at z = 0
  Eigen::Vector3d max_corner{2.5, 2.0, 2.6};
  std::array<Material, kNumRoomFaces> materials;
};

struct PointLight {
  Eigen::Vector3d position_world;
  float intensity = 1.0f;
};

struct Scene {
  Room room;
  std::vector<Primitive> objects;
  std::vector<PointLight> lights;
  float ambient = 0.3f;
  float light_falloff_distance = 3.0f;  // intensity halves at this distance from a light
  // Every surface's albedo is smooth fractal noise around its base colour instead of its
  // sharp-edged pattern (SmoothAlbedo): no corner anywhere but the geometry's. soft_textures
  // makes that noise coarser and of lower contrast (fewer, weaker texture corners).
  bool smooth_textures = false;
  bool soft_textures = false;
};

// The room with its furniture. The room, the lights and the set of classes are fixed; `seed`
// perturbs object placement, colours and texture phases within limits that keep every object
// clear of the camera path.
Scene BuildScene(std::uint64_t seed);

}  // namespace rgbds::synth
