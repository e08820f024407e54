#include "scene.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "hash.h"
#include "rgbds/core/units.h"

namespace rgbds::synth {
namespace {

// Seeded uniform numbers that do not depend on the standard library's distributions (whose output
// is implementation-defined), so a seed gives the same room everywhere.
class SeededRandom {
 public:
  explicit SeededRandom(std::uint64_t seed) : seed_(Mix64(seed ^ 0x5eedf00dULL)) {}
  double Uniform(double low, double high) {
    return low + (high - low) * ToUnitDouble(Hash(seed_, counter_++));
  }
  std::uint32_t Bits() { return static_cast<std::uint32_t>(Hash(seed_, counter_++) >> 32); }

 private:
  std::uint64_t seed_;
  std::uint64_t counter_ = 0;
};

Eigen::Matrix3d RotationAboutZ(double radians) {
  return Eigen::AngleAxisd(radians, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// A rigid placement of a group of parts (a table with its legs, a chair), yawing about world z.
struct GroupPlacement {
  Eigen::Vector3d origin_world = Eigen::Vector3d::Zero();
  double yaw = 0.0;

  Eigen::Vector3d ToWorld(const Eigen::Vector3d& p_group) const {
    return origin_world + RotationAboutZ(yaw) * p_group;
  }
};

class SceneBuilder {
 public:
  explicit SceneBuilder(std::uint64_t seed) : random_(seed) {}

  SeededRandom& random() { return random_; }

  // Varies a colour per channel by up to +-amount (relative), so that seeds differ in colour.
  Eigen::Array3f Jitter(const Eigen::Array3f& rgb, double amount = 0.08) {
    Eigen::Array3f out;
    for (int c = 0; c < 3; ++c) {
      out[c] = std::clamp(rgb[c] * static_cast<float>(1.0 + random_.Uniform(-amount, amount)),
                          0.02f, 0.98f);
    }
    return out;
  }

  Material MakeMaterial(Pattern pattern, const Eigen::Array3f& base, const Eigen::Array3f& accent) {
    Material material;
    material.pattern = pattern;
    material.base = Jitter(base);
    material.accent = Jitter(accent);
    material.seed = random_.Bits();
    return material;
  }

  void AddBox(std::uint8_t class_id, const Material& material, const GroupPlacement& group,
              const Eigen::Vector3d& center_group, const Eigen::Vector3d& half_extents,
              double yaw_in_group = 0.0) {
    Add(Shape::kBox, class_id, material, group, center_group, half_extents, yaw_in_group);
  }
  void AddCylinder(std::uint8_t class_id, const Material& material, const GroupPlacement& group,
                   const Eigen::Vector3d& center_group, double radius, double half_height) {
    Add(Shape::kCylinder, class_id, material, group, center_group,
        Eigen::Vector3d(radius, radius, half_height), random_.Uniform(0.0, 6.283));
  }
  void AddSphere(std::uint8_t class_id, const Material& material, const GroupPlacement& group,
                 const Eigen::Vector3d& center_group, double radius) {
    // Random orientation of the texture frame: the pattern of each ball is seen differently.
    const Eigen::Vector3d axis =
        Eigen::Vector3d(random_.Uniform(-1, 1), random_.Uniform(-1, 1), random_.Uniform(0.2, 1))
            .normalized();
    Primitive primitive;
    primitive.shape = Shape::kSphere;
    primitive.class_id = class_id;
    primitive.material = material;
    primitive.R_world_obj = Eigen::AngleAxisd(random_.Uniform(0, 6.283), axis).toRotationMatrix();
    primitive.center_world = group.ToWorld(center_group);
    primitive.half_extents = Eigen::Vector3d::Constant(radius);
    scene_.objects.push_back(primitive);
  }

  Scene& scene() { return scene_; }

 private:
  void Add(Shape shape, std::uint8_t class_id, const Material& material,
           const GroupPlacement& group, const Eigen::Vector3d& center_group,
           const Eigen::Vector3d& half_extents, double yaw_in_group) {
    Primitive primitive;
    primitive.shape = shape;
    primitive.class_id = class_id;
    primitive.material = material;
    primitive.R_world_obj = RotationAboutZ(group.yaw + yaw_in_group);
    primitive.center_world = group.ToWorld(center_group);
    primitive.half_extents = half_extents;
    scene_.objects.push_back(primitive);
  }

  SeededRandom random_;
  Scene scene_;
};

void AddRoom(SceneBuilder& builder) {
  Room& room = builder.scene().room;
  room.materials[kRoomFloor] =
      builder.MakeMaterial(Pattern::kParquet, {0.66f, 0.47f, 0.30f}, {0.30f, 0.19f, 0.10f});
  room.materials[kRoomCeiling] =
      builder.MakeMaterial(Pattern::kCeilingPanels, {0.86f, 0.85f, 0.80f}, {0.40f, 0.40f, 0.44f});
  // Each wall its own colour, so that opposite walls are not confused by place recognition.
  room.materials[kRoomWallMinX] =
      builder.MakeMaterial(Pattern::kWallpaper, {0.80f, 0.74f, 0.58f}, {0.45f, 0.30f, 0.22f});
  room.materials[kRoomWallMaxX] =
      builder.MakeMaterial(Pattern::kWallpaper, {0.60f, 0.72f, 0.80f}, {0.20f, 0.30f, 0.45f});
  room.materials[kRoomWallMinY] =
      builder.MakeMaterial(Pattern::kWallpaper, {0.78f, 0.64f, 0.70f}, {0.38f, 0.20f, 0.32f});
  room.materials[kRoomWallMaxY] =
      builder.MakeMaterial(Pattern::kWallpaper, {0.66f, 0.78f, 0.60f}, {0.22f, 0.38f, 0.20f});
}

void AddTableWithChairsAndItems(SceneBuilder& builder) {
  SeededRandom& random = builder.random();
  GroupPlacement table;
  table.origin_world = {random.Uniform(-0.08, 0.08), random.Uniform(-0.06, 0.06), 0.0};
  table.yaw = random.Uniform(-6.0, 6.0) * kRadiansPerDegree;

  const Material wood =
      builder.MakeMaterial(Pattern::kWood, {0.58f, 0.38f, 0.20f}, {0.28f, 0.15f, 0.07f});
  const Material metal =
      builder.MakeMaterial(Pattern::kMetal, {0.30f, 0.31f, 0.34f}, {0.70f, 0.70f, 0.72f});
  builder.AddBox(kTable, wood, table, {0.0, 0.0, 0.73}, {0.6, 0.4, 0.025});
  for (const double x : {-0.52, 0.52}) {
    for (const double y : {-0.32, 0.32}) {
      builder.AddCylinder(kTable, metal, table, {x, y, 0.3525}, 0.03, 0.3525);
    }
  }

  // Things on the table top (z = 0.755), at jittered slots that cannot overlap.
  const double top = 0.755;
  builder.AddBox(
      kBox, builder.MakeMaterial(Pattern::kCabinet, {0.80f, 0.30f, 0.22f}, {0.95f, 0.85f, 0.40f}),
      table, {0.30 + random.Uniform(-0.05, 0.05), 0.12 + random.Uniform(-0.05, 0.05), top + 0.08},
      {0.12, 0.09, 0.08}, random.Uniform(0.0, 90.0) * kRadiansPerDegree);
  builder.AddSphere(
      kBall, builder.MakeMaterial(Pattern::kBall, {0.90f, 0.80f, 0.20f}, {0.15f, 0.35f, 0.75f}),
      table, {-0.32 + random.Uniform(-0.05, 0.05), -0.15 + random.Uniform(-0.05, 0.05), top + 0.1},
      0.1);
  builder.AddCylinder(
      kVase, builder.MakeMaterial(Pattern::kVase, {0.25f, 0.55f, 0.60f}, {0.90f, 0.90f, 0.85f}),
      table, {-0.05 + random.Uniform(-0.05, 0.05), 0.20 + random.Uniform(-0.05, 0.05), top + 0.15},
      0.07, 0.15);

  // Two chairs at the ends of the table, backs away from it.
  for (const double side : {1.0, -1.0}) {
    GroupPlacement chair;
    chair.origin_world = table.ToWorld({side * 0.93, random.Uniform(-0.05, 0.05), 0.0});
    chair.yaw = table.yaw + (side > 0 ? 0.0 : 180.0 * kRadiansPerDegree) +
                random.Uniform(-10, 10) * kRadiansPerDegree;
    const Material fabric =
        builder.MakeMaterial(Pattern::kFabric, {0.25f, 0.35f, 0.62f}, {0.80f, 0.72f, 0.35f});
    const Material legs =
        builder.MakeMaterial(Pattern::kMetal, {0.22f, 0.20f, 0.20f}, {0.60f, 0.58f, 0.55f});
    builder.AddBox(kChair, fabric, chair, {0.0, 0.0, 0.45}, {0.21, 0.21, 0.025});
    builder.AddBox(kChair, fabric, chair, {0.19, 0.0, 0.70}, {0.02, 0.21, 0.20});
    for (const double x : {-0.18, 0.18}) {
      for (const double y : {-0.18, 0.18}) {
        builder.AddBox(kChair, legs, chair, {x, y, 0.2125}, {0.02, 0.02, 0.2125});
      }
    }
  }
}

void AddFurnitureAlongWalls(SceneBuilder& builder) {
  SeededRandom& random = builder.random();
  const Room& room = builder.scene().room;
  const GroupPlacement world;

  // A tall cabinet against the +x wall with a small vase on it.
  const double cabinet_y = -1.1 + random.Uniform(-0.25, 0.25);
  builder.AddBox(
      kBox, builder.MakeMaterial(Pattern::kCabinet, {0.85f, 0.82f, 0.74f}, {0.35f, 0.25f, 0.18f}),
      world, {room.max_corner.x() - 0.26, cabinet_y, 0.55}, {0.25, 0.45, 0.55});
  builder.AddCylinder(
      kVase, builder.MakeMaterial(Pattern::kVase, {0.75f, 0.30f, 0.35f}, {0.95f, 0.80f, 0.55f}),
      world, {room.max_corner.x() - 0.26, cabinet_y + 0.2, 1.1 + 0.12}, 0.06, 0.12);
  // A low sideboard against the +y wall.
  builder.AddBox(
      kBox, builder.MakeMaterial(Pattern::kCabinet, {0.40f, 0.55f, 0.42f}, {0.90f, 0.88f, 0.80f}),
      world, {-1.2 + random.Uniform(-0.3, 0.3), room.max_corner.y() - 0.23, 0.4},
      {0.55, 0.22, 0.4});
  // A crate in a corner, turned.
  builder.AddBox(
      kBox, builder.MakeMaterial(Pattern::kCabinet, {0.72f, 0.55f, 0.32f}, {0.25f, 0.18f, 0.10f}),
      world, {-2.0 + random.Uniform(-0.1, 0.1), -1.5 + random.Uniform(-0.1, 0.1), 0.22},
      {0.22, 0.22, 0.22}, random.Uniform(10.0, 40.0) * kRadiansPerDegree);
  // A big ball on the floor and a tall floor vase.
  builder.AddSphere(
      kBall, builder.MakeMaterial(Pattern::kBall, {0.85f, 0.20f, 0.20f}, {0.95f, 0.95f, 0.90f}),
      world, {1.85 + random.Uniform(-0.1, 0.1), 1.35 + random.Uniform(-0.1, 0.1), 0.25}, 0.25);
  builder.AddCylinder(
      kVase, builder.MakeMaterial(Pattern::kVase, {0.30f, 0.30f, 0.55f}, {0.85f, 0.75f, 0.30f}),
      world, {-2.05 + random.Uniform(-0.08, 0.08), 1.0 + random.Uniform(-0.1, 0.1), 0.45}, 0.18,
      0.45);

  // Paintings, 2.4 cm thick, one on each wall.
  const double thickness = 0.012;
  const Eigen::Array3f frame_colour{0.12f, 0.10f, 0.08f};
  const Eigen::Array3f canvas_colour{0.92f, 0.90f, 0.84f};
  builder.AddBox(kPainting, builder.MakeMaterial(Pattern::kPainting, canvas_colour, frame_colour),
                 world,
                 {0.2 + random.Uniform(-0.3, 0.3), room.min_corner.y() + thickness,
                  1.55 + random.Uniform(-0.1, 0.1)},
                 {0.6, thickness, 0.4});
  builder.AddBox(kPainting, builder.MakeMaterial(Pattern::kPainting, canvas_colour, frame_colour),
                 world,
                 {room.min_corner.x() + thickness, -0.2 + random.Uniform(-0.3, 0.3),
                  1.5 + random.Uniform(-0.1, 0.1)},
                 {thickness, 0.5, 0.35});
  builder.AddBox(kPainting, builder.MakeMaterial(Pattern::kPainting, canvas_colour, frame_colour),
                 world,
                 {0.9 + random.Uniform(-0.2, 0.2), room.max_corner.y() - thickness,
                  1.6 + random.Uniform(-0.1, 0.1)},
                 {0.45, thickness, 0.3});
  builder.AddBox(kPainting, builder.MakeMaterial(Pattern::kPainting, canvas_colour, frame_colour),
                 world,
                 {room.max_corner.x() - thickness, 0.9 + random.Uniform(-0.2, 0.2),
                  1.5 + random.Uniform(-0.1, 0.1)},
                 {thickness, 0.4, 0.3});

  // A rug under the table.
  GroupPlacement rug;
  rug.origin_world = {random.Uniform(-0.1, 0.1), random.Uniform(-0.1, 0.1), 0.0};
  rug.yaw = random.Uniform(-6.0, 6.0) * kRadiansPerDegree;
  builder.AddBox(kRug,
                 builder.MakeMaterial(Pattern::kRug, {0.62f, 0.16f, 0.14f}, {0.92f, 0.80f, 0.52f}),
                 rug, {0.0, 0.0, 0.005}, {1.25, 0.85, 0.005});
}

}  // namespace

const std::array<ClassInfo, kNumClasses>& SemanticClasses() {
  static const std::array<ClassInfo, kNumClasses> kClasses = {{
      {kVoid, "void", {0, 0, 0}},
      {kFloor, "floor", {152, 102, 51}},
      {kWall, "wall", {174, 199, 232}},
      {kCeiling, "ceiling", {255, 187, 120}},
      {kTable, "table", {44, 160, 44}},
      {kBox, "box", {214, 39, 40}},
      {kBall, "ball", {255, 152, 150}},
      {kVase, "vase", {148, 103, 189}},
      {kChair, "chair", {31, 119, 180}},
      {kPainting, "painting", {227, 119, 194}},
      {kRug, "rug", {188, 189, 34}},
  }};
  return kClasses;
}

std::array<Eigen::Vector3d, 8> Primitive::WorldCorners() const {
  // A sphere's rotation only turns its texture: its tightest box is aligned with the world.
  const Eigen::Matrix3d R_world_box =
      shape == Shape::kSphere ? Eigen::Matrix3d::Identity() : R_world_obj;
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d sign((i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0);
    corners[i] = center_world + R_world_box * sign.cwiseProduct(half_extents);
  }
  return corners;
}

double Primitive::BoundingBoxDistance(const Eigen::Vector3d& p_world) const {
  const Eigen::Matrix3d R_world_box =
      shape == Shape::kSphere ? Eigen::Matrix3d::Identity() : R_world_obj;
  const Eigen::Vector3d p_box = R_world_box.transpose() * (p_world - center_world);
  return (p_box.cwiseAbs() - half_extents).cwiseMax(0.0).norm();
}

Scene BuildScene(std::uint64_t seed) {
  SceneBuilder builder(seed);
  AddRoom(builder);
  AddTableWithChairsAndItems(builder);
  AddFurnitureAlongWalls(builder);

  Scene& scene = builder.scene();
  scene.lights = {
      {{-1.2, -0.9, 2.35}, 0.8f},
      {{1.3, 0.8, 2.35}, 0.8f},
      {{0.2, 1.6, 1.9}, 0.45f},
  };
  return scene;
}

}  // namespace rgbds::synth
