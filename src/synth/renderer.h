#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "rgbds/core/camera.h"
#include "rgbds/core/pose.h"
#include "scene.h"
#include "texture.h"

namespace rgbds::synth {

// One rendered frame, before it is written (and before any sensor noise).
struct RenderedFrame {
  cv::Mat rgb;        // CV_8UC3, RGB order, mean of 2x2 stratified samples per pixel
  cv::Mat depth;      // CV_32FC1, metres along the optical axis of the pixel-centre ray
  cv::Mat class_ids;  // CV_8UC1, class of the surface the pixel-centre ray hits
  cv::Mat incidence;  // CV_32FC1, cosine between the centre ray and the surface normal
};

// The nearest surface along a ray.
struct RayHit {
  double t = 0.0;   // ray parameter; with a ray direction of unit camera z this is the depth
  int object = -1;  // index into Scene::objects, -1 for the room
  int face = 0;     // box: 2 * axis + (positive side); cylinder: 0 side, 1 cap; room: RoomFace
};

// Ray casts the analytic scene on the CPU. Per frame, every object's bounding box is projected
// into the image and binned into screen tiles, so a ray is only tested against the few objects
// whose box covers its tile (the room box is always hit last).
class SceneRenderer {
 public:
  SceneRenderer(const Scene& scene, const PinholeCamera& camera);

  // Renders into `frame` (allocated on first use). `threads` <= 0 uses OpenMP's default.
  void Render(const Pose& T_world_cam, int threads, RenderedFrame* frame);

  // The hit of the ray through image point (u, v) (pixel units, pixel centres at integers) with
  // the camera at T_world_cam, tested against every object. Slow; for tests.
  RayHit TraceUnculled(const Pose& T_world_cam, double u, double v) const;

 private:
  // An object as seen from the current camera: rays are (u, v, 1) mapped by pixel_to_dir_obj.
  struct ObjectView {
    Eigen::Vector3d origin_obj;
    Eigen::Matrix3d pixel_to_dir_obj;
    // Conservative image rectangle and nearest depth of the object's bounding box: rays outside
    // the rectangle, or that already hit something nearer, skip the intersection test.
    double u_min = 0.0, u_max = 0.0, v_min = 0.0, v_max = 0.0;
    double min_depth = 0.0;
  };
  struct FrameGeometry {
    Eigen::Vector3d origin_world;
    Eigen::Matrix3d pixel_to_dir_world;
    std::vector<ObjectView> objects;
  };

  FrameGeometry ComputeGeometry(const Pose& T_world_cam) const;
  // Fills the objects' screen rectangles and bins them into tiles, nearest first.
  void BinObjectsIntoTiles(const Pose& T_world_cam, FrameGeometry* geometry);

  // Nearest hit among `candidates` (object indices sorted by min_depth), falling back to the room.
  template <typename Candidates>
  RayHit Trace(const FrameGeometry& geometry, const Candidates& candidates, double u,
               double v) const;
  // The surface point, normal and material where the ray through (u, v) hit.
  struct SurfaceHit {
    Eigen::Vector3d p_world;
    Eigen::Vector3d normal_world;
    Eigen::Vector3d d_world;  // ray direction (unit camera z, not unit length)
    SurfacePoint surface;
    const Material* material = nullptr;
  };
  SurfaceHit Surface(const FrameGeometry& geometry, const RayHit& hit, double u, double v) const;
  // Albedo times Lambertian lighting from the point lights plus ambient.
  Eigen::Array3f Shade(const SurfaceHit& hit) const;

  const Scene& scene_;
  PinholeCamera camera_;
  Eigen::Matrix3d K_inverse_;
  int tiles_x_ = 0;
  int tiles_y_ = 0;
  std::vector<std::vector<std::uint16_t>> tile_objects_;  // [tiles_y * tiles_x] object indices
  FrameGeometry geometry_;
};

}  // namespace rgbds::synth
