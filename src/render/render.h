// CPU ray-cast rendering of object models with Embree 3 (kept behind a pimpl).
//
// Each model is put into its own Embree scene once; a pose is applied by transforming the
// camera rays into model coordinates, so rendering many poses of one model (templates, PSO
// particles) never rebuilds a BVH. Scenes of several models (synthetic data, occlusion) use
// Embree instancing and report a per-pixel instance index.
//
// Pixel (u, v) is rendered along the ray through the pixel centre at integer coordinates
// (the Camera convention). Rendering is thread-safe: any number of threads may call the
// Render* functions of one Renderer concurrently.
//
// BOP's ground-truth masks match these renders with cx and cy lowered by 0.5 px (its renderer
// samples pixel corners), so boxes from these renders lie about 1 px right and down of BOP's
// bbox_obj (docs/DECISIONS.md).
//
// Any region or stride reproduces the full render's pixels bit for bit (each ray depends on
// its pixel only); packets of rays whose pixels lie outside the projected model box are not
// traced.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/object_model.h"
#include "core/rigid3.h"

namespace cascade {

// Which pixels to render: the pixels roi.x + i * stride, roi.y + j * stride inside `roi`
// (clipped to the image). Output images have ceil(roi.width / stride) columns and
// ceil(roi.height / stride) rows. An empty roi means the whole image.
struct RenderRegion {
  cv::Rect roi;
  int stride = 1;

  static RenderRegion Full() { return {}; }
  // The region actually rendered for `camera`: roi clipped to the image.
  cv::Rect Resolve(const Camera& camera) const;
  cv::Size OutputSize(const Camera& camera) const;
};

enum RenderOutput : unsigned {
  kRenderDepth = 1u << 0,
  kRenderNormals = 1u << 1,
  kRenderMask = 1u << 2,
  kRenderColor = 1u << 3,
  kRenderInstance = 1u << 4,
  kRenderAll = 0x1f,
};

struct RenderOptions {
  unsigned outputs = kRenderDepth | kRenderNormals | kRenderMask;
  // Shading of the colour image: colour = albedo * (ambient + diffuse * max(0, n . l)),
  // albedo from the vertex colours (or default_color when the mesh has none).
  Eigen::Vector3d light_direction_cam = Eigen::Vector3d(0, 0, -1);  // towards the light
  double ambient = 0.3;   // [0, 1]
  double diffuse = 0.7;   // [0, 1]
  Eigen::Vector3d default_color = Eigen::Vector3d(0.7, 0.7, 0.7);  // RGB in [0, 1]
  // Normals: true = interpolated vertex normals (smooth), false = triangle normals.
  bool smooth_normals = true;

  void Check() const;
};

// Output of one render. Images not requested are empty.
struct Rendering {
  cv::Rect roi;     // the rendered region in image coordinates
  int stride = 1;
  cv::Mat depth;    // CV_32F, camera z in mm, 0 where nothing was hit
  cv::Mat normals;  // CV_32FC3, unit camera-frame normals facing the camera, 0 where no hit
  cv::Mat mask;     // CV_8U, 255 where hit
  cv::Mat color;    // CV_8UC3, BGR shaded colour, 0 where no hit
  cv::Mat instance; // CV_32S, index into the instance list, -1 where no hit

  // Number of hit pixels.
  int HitCount() const;
};

// One object placed in a multi-object scene.
struct RenderInstance {
  int model = 0;  // index returned by Renderer::AddModel
  Rigid3d cam_from_model;
  // Overrides the mesh colour for this instance when all components are >= 0 (RGB, [0, 1]).
  Eigen::Vector3d color = Eigen::Vector3d::Constant(-1.0);
};

class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;

  // Builds the BVH of the model's mesh; returns its index. Not thread-safe with Render*.
  int AddModel(const ObjectModel& model);
  int AddMesh(const Mesh& mesh);
  int NumModels() const;

  // One model at one pose.
  Rendering Render(int model, const Rigid3d& cam_from_model, const Camera& camera,
                   const RenderRegion& region = {}, const RenderOptions& options = {}) const;

  // As Render, but writes into `out`, reusing its images when their size and type already
  // fit (no allocation in a steady loop, e.g. one Rendering per PSO thread).
  void RenderInto(int model, const Rigid3d& cam_from_model, const Camera& camera,
                  const RenderRegion& region, const RenderOptions& options,
                  Rendering& out) const;

  // One model at many poses, in parallel over poses with OpenMP.
  std::vector<Rendering> RenderBatch(int model, const std::vector<Rigid3d>& cam_from_model,
                                     const Camera& camera, const RenderRegion& region = {},
                                     const RenderOptions& options = {}) const;
  // As RenderBatch, writing into `out` (resized to the number of poses) and reusing the images
  // of its elements, so repeated batches (PSO generations) do not allocate.
  void RenderBatchInto(int model, const std::vector<Rigid3d>& cam_from_model,
                       const Camera& camera, const RenderRegion& region,
                       const RenderOptions& options, std::vector<Rendering>& out) const;

  // Several models in one scene; `instance` gives the index into `instances` per pixel.
  Rendering RenderScene(const std::vector<RenderInstance>& instances, const Camera& camera,
                        const RenderRegion& region = {}, const RenderOptions& options = {}) const;

  // Rays per packet used by the kernel (8 or 16, whichever the CPU traces natively).
  int PacketSize() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Image-space bounding box of a model's vertices at a pose (clipped to the image; empty if
// the model is behind the camera or outside the image).
cv::Rect ProjectedBox(const Mesh& mesh, const Rigid3d& cam_from_model, const Camera& camera);

// Draws the silhouette contour of `model` at `cam_from_model` over `bgr` (CV_8UC3 of the
// camera's size) in `color` (BGR) with `thickness` px, and `label` (when not empty) next to
// the silhouette's bounding box. The contour comes from the rendered mask (cv::findContours).
// Returns the silhouette's bounding box (empty when the object is not visible).
cv::Rect DrawPoseContour(cv::Mat& bgr, const Renderer& renderer, int model,
                         const Rigid3d& cam_from_model, const Camera& camera,
                         const cv::Scalar& color, const std::string& label, int thickness = 2);

}  // namespace cascade
