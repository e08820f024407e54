#include "renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <omp.h>

#include "texture.h"

namespace rgbds::synth {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// Hits closer than this along the ray are ignored; the camera stays far from every surface.
constexpr double kMinRayT = 1e-6;
// Image tiles over which objects are binned: small enough that most hold 0-3 objects.
constexpr int kTileSize = 16;
// Objects are clipped at this camera depth before projecting their bounding boxes.
constexpr double kNearClip = 1e-3;

// Offsets of the 2x2 stratified colour samples from the pixel centre.
constexpr double kSampleOffsets[4][2] = {
    {-0.25, -0.25}, {0.25, -0.25}, {-0.25, 0.25}, {0.25, 0.25}};

// Entry of the ray o + t d (from outside) into the box |p| <= half.
bool IntersectBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& half,
                  double* t, int* face) {
  double t_near = -kInfinity;
  double t_far = kInfinity;
  int near_axis = 0;
  for (int axis = 0; axis < 3; ++axis) {
    if (d[axis] == 0.0) {
      if (std::abs(o[axis]) > half[axis]) return false;
      continue;
    }
    const double inverse = 1.0 / d[axis];
    double t0 = (-half[axis] - o[axis]) * inverse;
    double t1 = (half[axis] - o[axis]) * inverse;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      near_axis = axis;
    }
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return false;
  }
  if (t_near <= kMinRayT) return false;
  *t = t_near;
  *face = 2 * near_axis + (d[near_axis] < 0.0 ? 1 : 0);
  return true;
}

bool IntersectSphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double radius, double* t) {
  const double a = d.squaredNorm();
  const double b = d.dot(o);
  const double c = o.squaredNorm() - radius * radius;
  const double discriminant = b * b - a * c;
  if (discriminant < 0.0) return false;
  const double entry = (-b - std::sqrt(discriminant)) / a;
  if (entry <= kMinRayT) return false;
  *t = entry;
  return true;
}

// A capped cylinder around the z axis: |z| <= half_height, x^2 + y^2 <= radius^2.
bool IntersectCylinder(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double radius,
                       double half_height, double* t, int* face) {
  double best = kInfinity;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 0.0) {
    const double b = d.x() * o.x() + d.y() * o.y();
    const double c = o.x() * o.x() + o.y() * o.y() - radius * radius;
    const double discriminant = b * b - a * c;
    if (discriminant >= 0.0) {
      const double entry = (-b - std::sqrt(discriminant)) / a;
      if (entry > kMinRayT && std::abs(o.z() + entry * d.z()) <= half_height) {
        best = entry;
        *face = 0;
      }
    }
  }
  if (std::abs(o.z()) > half_height && d.z() != 0.0) {
    const double cap_z = o.z() > 0.0 ? half_height : -half_height;
    const double entry = (cap_z - o.z()) / d.z();
    if (entry > kMinRayT && entry < best) {
      const double x = o.x() + entry * d.x();
      const double y = o.y() + entry * d.y();
      if (x * x + y * y <= radius * radius) {
        best = entry;
        *face = 1;
      }
    }
  }
  if (best == kInfinity) return false;
  *t = best;
  return true;
}

// Exit of the ray from inside the room box.
RayHit IntersectRoomFromInside(const Room& room, const Eigen::Vector3d& o,
                               const Eigen::Vector3d& d) {
  static constexpr int kMinFace[3] = {kRoomWallMinX, kRoomWallMinY, kRoomFloor};
  static constexpr int kMaxFace[3] = {kRoomWallMaxX, kRoomWallMaxY, kRoomCeiling};
  RayHit hit;
  hit.t = kInfinity;
  for (int axis = 0; axis < 3; ++axis) {
    if (d[axis] > 0.0) {
      const double t = (room.max_corner[axis] - o[axis]) / d[axis];
      if (t < hit.t) {
        hit.t = t;
        hit.face = kMaxFace[axis];
      }
    } else if (d[axis] < 0.0) {
      const double t = (room.min_corner[axis] - o[axis]) / d[axis];
      if (t < hit.t) {
        hit.t = t;
        hit.face = kMinFace[axis];
      }
    }
  }
  return hit;
}

std::uint8_t RoomFaceClass(int face) {
  if (face == kRoomFloor) return kFloor;
  if (face == kRoomCeiling) return kCeiling;
  return kWall;
}

Eigen::Vector3d RoomFaceNormal(int face) {
  switch (face) {
    case kRoomFloor:
      return Eigen::Vector3d::UnitZ();
    case kRoomCeiling:
      return -Eigen::Vector3d::UnitZ();
    case kRoomWallMinX:
      return Eigen::Vector3d::UnitX();
    case kRoomWallMaxX:
      return -Eigen::Vector3d::UnitX();
    case kRoomWallMinY:
      return Eigen::Vector3d::UnitY();
    default:
      return -Eigen::Vector3d::UnitY();
  }
}

// The two in-plane coordinates of a point on a box face of the given axis.
Eigen::Vector2f InPlane(const Eigen::Vector3d& p, int axis) {
  if (axis == 0) return {static_cast<float>(p.y()), static_cast<float>(p.z())};
  if (axis == 1) return {static_cast<float>(p.x()), static_cast<float>(p.z())};
  return {static_cast<float>(p.x()), static_cast<float>(p.y())};
}

}  // namespace

SceneRenderer::SceneRenderer(const Scene& scene, const PinholeCamera& camera)
    : scene_(scene), camera_(camera), K_inverse_(camera.K().inverse()) {
  tiles_x_ = (camera.width() + kTileSize - 1) / kTileSize;
  tiles_y_ = (camera.height() + kTileSize - 1) / kTileSize;
  tile_objects_.resize(static_cast<std::size_t>(tiles_x_) * tiles_y_);
}

SceneRenderer::FrameGeometry SceneRenderer::ComputeGeometry(const Pose& T_world_cam) const {
  FrameGeometry geometry;
  geometry.origin_world = T_world_cam.translation();
  // Directions with unit camera z: the ray parameter of a hit is its depth along the optical axis.
  geometry.pixel_to_dir_world = T_world_cam.rotation() * K_inverse_;
  geometry.objects.resize(scene_.objects.size());
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    const Primitive& object = scene_.objects[i];
    const Eigen::Matrix3d R_obj_world = object.R_world_obj.transpose();
    geometry.objects[i].origin_obj = R_obj_world * (geometry.origin_world - object.center_world);
    geometry.objects[i].pixel_to_dir_obj = R_obj_world * geometry.pixel_to_dir_world;
    // Until BinObjectsIntoTiles narrows them: the whole image, any depth.
    geometry.objects[i].u_min = geometry.objects[i].v_min = -kInfinity;
    geometry.objects[i].u_max = geometry.objects[i].v_max = kInfinity;
    geometry.objects[i].min_depth = 0.0;
  }
  return geometry;
}

void SceneRenderer::BinObjectsIntoTiles(const Pose& T_world_cam, FrameGeometry* geometry) {
  for (auto& objects : tile_objects_) objects.clear();
  const Pose T_cam_world = T_world_cam.inverse();
  const double width = camera_.width();
  const double height = camera_.height();
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    const Primitive& object = scene_.objects[i];
    double u_min = kInfinity, u_max = -kInfinity, v_min = kInfinity, v_max = -kInfinity;
    double min_depth = kInfinity;
    const auto include = [&](const Eigen::Vector3d& p_cam) {
      min_depth = std::min(min_depth, p_cam.z());
      const Eigen::Vector2d pixel = camera_.Project(p_cam);
      u_min = std::min(u_min, pixel.x());
      u_max = std::max(u_max, pixel.x());
      v_min = std::min(v_min, pixel.y());
      v_max = std::max(v_max, pixel.y());
    };
    if (object.BoundingBoxDistance(T_world_cam.translation()) == 0.0) {
      u_min = v_min = -kInfinity;
      u_max = v_max = kInfinity;
      min_depth = 0.0;
    } else {
      // The box clipped at the near plane is the convex hull of the corners in front of it and of
      // the edge crossings; its image is inside the bounding rectangle of their projections.
      std::array<Eigen::Vector3d, 8> corners_cam;
      const auto corners_world = object.WorldCorners();
      for (int c = 0; c < 8; ++c) corners_cam[c] = T_cam_world * corners_world[c];
      for (int c = 0; c < 8; ++c) {
        if (corners_cam[c].z() >= kNearClip) include(corners_cam[c]);
        for (const int bit : {1, 2, 4}) {
          const int other = c | bit;
          if (other == c) continue;
          const Eigen::Vector3d& a = corners_cam[c];
          const Eigen::Vector3d& b = corners_cam[other];
          if ((a.z() < kNearClip) != (b.z() < kNearClip)) {
            const double s = (kNearClip - a.z()) / (b.z() - a.z());
            Eigen::Vector3d crossing = a + s * (b - a);
            crossing.z() = kNearClip;
            include(crossing);
          }
        }
      }
      if (u_min > u_max) continue;  // entirely behind the camera
    }
    // One pixel of margin covers the colour samples a quarter pixel off the centre (and rounding).
    u_min -= 1.0;
    v_min -= 1.0;
    u_max += 1.0;
    v_max += 1.0;
    if (u_max < 0.0 || v_max < 0.0 || u_min > width || v_min > height) continue;
    ObjectView& view = geometry->objects[i];
    view.u_min = u_min;
    view.u_max = u_max;
    view.v_min = v_min;
    view.v_max = v_max;
    view.min_depth = min_depth;
    const auto tile_of = [](double pixel, int tiles) {
      const double tile = std::floor(pixel / kTileSize);
      return static_cast<int>(std::clamp(tile, 0.0, static_cast<double>(tiles - 1)));
    };
    const int tx0 = tile_of(u_min, tiles_x_);
    const int tx1 = tile_of(u_max, tiles_x_);
    const int ty0 = tile_of(v_min, tiles_y_);
    const int ty1 = tile_of(v_max, tiles_y_);
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx) {
        tile_objects_[static_cast<std::size_t>(ty) * tiles_x_ + tx].push_back(
            static_cast<std::uint16_t>(i));
      }
    }
  }
  // Nearest first, so that a ray can stop at the first object beyond its current hit.
  for (auto& objects : tile_objects_) {
    std::sort(objects.begin(), objects.end(), [&](std::uint16_t a, std::uint16_t b) {
      return geometry->objects[a].min_depth < geometry->objects[b].min_depth;
    });
  }
}

template <typename Candidates>
RayHit SceneRenderer::Trace(const FrameGeometry& geometry, const Candidates& candidates, double u,
                            double v) const {
  const Eigen::Vector3d pixel(u, v, 1.0);
  RayHit best;
  best.t = kInfinity;
  for (const auto index : candidates) {
    const ObjectView& view = geometry.objects[index];
    if (view.min_depth >= best.t) break;
    if (u < view.u_min || u > view.u_max || v < view.v_min || v > view.v_max) continue;
    const Primitive& object = scene_.objects[index];
    const Eigen::Vector3d d = view.pixel_to_dir_obj * pixel;
    double t = 0.0;
    int face = 0;
    bool hit = false;
    switch (object.shape) {
      case Shape::kBox:
        hit = IntersectBox(view.origin_obj, d, object.half_extents, &t, &face);
        break;
      case Shape::kSphere:
        hit = IntersectSphere(view.origin_obj, d, object.half_extents.x(), &t);
        break;
      case Shape::kCylinder:
        hit = IntersectCylinder(view.origin_obj, d, object.half_extents.x(),
                                object.half_extents.z(), &t, &face);
        break;
    }
    if (hit && t < best.t) {
      best.t = t;
      best.object = static_cast<int>(index);
      best.face = face;
    }
  }
  if (best.object >= 0) return best;
  return IntersectRoomFromInside(scene_.room, geometry.origin_world,
                                 geometry.pixel_to_dir_world * pixel);
}

SceneRenderer::SurfaceHit SceneRenderer::Surface(const FrameGeometry& geometry, const RayHit& hit,
                                                 double u, double v) const {
  const Eigen::Vector3d pixel(u, v, 1.0);
  SurfaceHit result;
  result.d_world = geometry.pixel_to_dir_world * pixel;
  result.p_world = geometry.origin_world + hit.t * result.d_world;
  const Eigen::Vector3d& p_world = result.p_world;
  SurfacePoint& surface = result.surface;
  surface.face = hit.face;
  Eigen::Vector3d& normal_world = result.normal_world;
  const Material*& material = result.material;
  if (hit.object < 0) {
    normal_world = RoomFaceNormal(hit.face);
    material = &scene_.room.materials[hit.face];
    surface.p_texture = p_world.cast<float>();
    const int axis = (hit.face == kRoomFloor || hit.face == kRoomCeiling)       ? 2
                     : (hit.face == kRoomWallMinX || hit.face == kRoomWallMaxX) ? 0
                                                                                : 1;
    surface.face_uv = InPlane(p_world, axis);
  } else {
    const Primitive& object = scene_.objects[hit.object];
    const ObjectView& view = geometry.objects[hit.object];
    const Eigen::Vector3d p_obj = view.origin_obj + hit.t * (view.pixel_to_dir_obj * pixel);
    const Eigen::Vector3d& half = object.half_extents;
    material = &object.material;
    surface.p_texture = p_obj.cast<float>();
    Eigen::Vector3d normal_obj = Eigen::Vector3d::Zero();
    switch (object.shape) {
      case Shape::kBox: {
        const int axis = hit.face / 2;
        normal_obj[axis] = (hit.face % 2 == 1) ? 1.0 : -1.0;
        surface.face_uv = InPlane(p_obj, axis);
        surface.face_half_size = InPlane(half, axis);
        break;
      }
      case Shape::kSphere:
        normal_obj = p_obj / half.x();
        surface.radius = static_cast<float>(half.x());
        break;
      case Shape::kCylinder:
        if (hit.face == 0) {
          normal_obj = Eigen::Vector3d(p_obj.x(), p_obj.y(), 0.0) / half.x();
          surface.face_uv = {static_cast<float>(std::atan2(p_obj.y(), p_obj.x()) * half.x()),
                             static_cast<float>(p_obj.z())};
        } else {
          normal_obj.z() = p_obj.z() > 0.0 ? 1.0 : -1.0;
          surface.face_uv = InPlane(p_obj, 2);
          surface.face = p_obj.z() > 0.0 ? 1 : 2;
        }
        break;
    }
    normal_world = object.R_world_obj * normal_obj;
  }
  return result;
}

Eigen::Array3f SceneRenderer::Shade(const SurfaceHit& hit) const {
  const Eigen::Vector3d& p_world = hit.p_world;
  const Eigen::Vector3d& normal_world = hit.normal_world;
  float lighting = scene_.ambient;
  const double falloff = 1.0 / (scene_.light_falloff_distance * scene_.light_falloff_distance);
  for (const PointLight& light : scene_.lights) {
    const Eigen::Vector3d to_light = light.position_world - p_world;
    const double distance_squared = to_light.squaredNorm();
    const double cosine = normal_world.dot(to_light) / std::sqrt(distance_squared);
    if (cosine > 0.0) {
      lighting += static_cast<float>(light.intensity * cosine / (1.0 + distance_squared * falloff));
    }
  }
  const Eigen::Array3f albedo = scene_.smooth_textures
                                    ? SmoothAlbedo(*hit.material, hit.surface, scene_.soft_textures)
                                    : Albedo(*hit.material, hit.surface);
  return albedo * lighting;
}

void SceneRenderer::Render(const Pose& T_world_cam, int threads, RenderedFrame* frame) {
  const int width = camera_.width();
  const int height = camera_.height();
  frame->rgb.create(height, width, CV_8UC3);
  frame->depth.create(height, width, CV_32FC1);
  frame->class_ids.create(height, width, CV_8UC1);
  frame->incidence.create(height, width, CV_32FC1);
  geometry_ = ComputeGeometry(T_world_cam);
  BinObjectsIntoTiles(T_world_cam, &geometry_);

  const int tile_count = tiles_x_ * tiles_y_;
  const int thread_count = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(thread_count)
  for (int tile = 0; tile < tile_count; ++tile) {
    const std::vector<std::uint16_t>& candidates = tile_objects_[tile];
    const int u0 = (tile % tiles_x_) * kTileSize;
    const int v0 = (tile / tiles_x_) * kTileSize;
    const int u1 = std::min(u0 + kTileSize, width);
    const int v1 = std::min(v0 + kTileSize, height);
    for (int v = v0; v < v1; ++v) {
      auto* rgb_row = frame->rgb.ptr<cv::Vec3b>(v);
      auto* depth_row = frame->depth.ptr<float>(v);
      auto* class_row = frame->class_ids.ptr<std::uint8_t>(v);
      auto* incidence_row = frame->incidence.ptr<float>(v);
      for (int u = u0; u < u1; ++u) {
        // Depth, class and incidence come from the pixel-centre ray only: averaging them across an
        // edge would invent surfaces that do not exist.
        const RayHit centre = Trace(geometry_, candidates, u, v);
        depth_row[u] = static_cast<float>(centre.t);
        class_row[u] =
            centre.object < 0 ? RoomFaceClass(centre.face) : scene_.objects[centre.object].class_id;
        const SurfaceHit centre_surface = Surface(geometry_, centre, u, v);
        incidence_row[u] =
            static_cast<float>(std::abs(centre_surface.normal_world.dot(centre_surface.d_world)) /
                               centre_surface.d_world.norm());
        Eigen::Array3f colour = Eigen::Array3f::Zero();
        for (const auto& offset : kSampleOffsets) {
          const double su = u + offset[0];
          const double sv = v + offset[1];
          colour += Shade(Surface(geometry_, Trace(geometry_, candidates, su, sv), su, sv));
        }
        const Eigen::Array3f mean = (colour * (255.0f / 4.0f)).cwiseMax(0.0f).cwiseMin(255.0f);
        rgb_row[u] = cv::Vec3b(static_cast<std::uint8_t>(mean[0] + 0.5f),
                               static_cast<std::uint8_t>(mean[1] + 0.5f),
                               static_cast<std::uint8_t>(mean[2] + 0.5f));
      }
    }
  }
}

RayHit SceneRenderer::TraceUnculled(const Pose& T_world_cam, double u, double v) const {
  std::vector<std::uint16_t> all(scene_.objects.size());
  std::iota(all.begin(), all.end(), std::uint16_t{0});
  return Trace(ComputeGeometry(T_world_cam), all, u, v);
}

}  // namespace rgbds::synth
