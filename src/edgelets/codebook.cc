// The codebook of the views' constellations: training from CAD and the codebook file.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/binary_io.h"
#include "core/errors.h"
#include "edgelets/edgelets.h"
#include "render/render.h"

namespace cascade {

ViewpointOptions EdgeletTrainOptions::DefaultViews() {
  ViewpointOptions v = ViewpointOptions::Sphere();
  v.view_step = 15.0 * M_PI / 180;
  v.inplane_min = v.inplane_max = 0.0;
  // The descriptor is invariant to the in-plane rotation, so a symmetry's equivalent views are
  // other in-plane rotations of kept ones only for continuous symmetries; the cut is left to
  // them (see docs/DECISIONS.md).
  v.use_symmetries = false;
  return v;
}

ChamferTemplateOptions EdgeletTrainOptions::DefaultViewEdges() {
  ChamferTemplateOptions o;
  o.max_points = 5000;
  o.min_points = 1;
  return o;
}

void EdgeletTrainOptions::Check() const {
  views.Check();
  CASCADE_INPUT_CHECK(views.inplane_min == views.inplane_max,
                      "edgelets.views: one in-plane rotation per direction (the similarity "
                      "covers the others)");
  CASCADE_INPUT_CHECK(!object_sizes.empty() && object_sizes.size() <= 8,
                      "edgelets.object_sizes_px must hold 1 to 8 sizes");
  for (double size : object_sizes)
    CASCADE_INPUT_CHECK(size >= 20 && size <= 1000,
                        "edgelets.object_sizes_px must lie in [20, 1000]");
  view_edges.Check();
  edgelets.Check();
  tracing.Check();
  descriptor.Check();
  CASCADE_INPUT_CHECK(verify_points >= 10 && verify_points <= 2000,
                      "edgelets.verify_points must lie in [10, 2000]");
  CASCADE_INPUT_CHECK(interior_points >= 0 && interior_points <= 2000,
                      "edgelets.interior_points must lie in [0, 2000]");
  CASCADE_INPUT_CHECK(interior_margin > 0, "edgelets.interior_margin_px must be positive");
  CASCADE_INPUT_CHECK(max_bucket >= 1, "edgelets.max_bucket must be at least 1");
}

std::pair<uint32_t, uint32_t> EdgeletCodebook::Lookup(uint64_t key) const {
  const auto it = std::lower_bound(keys.begin(), keys.end(), key);
  if (it == keys.end() || *it != key) return {0, 0};
  const size_t i = static_cast<size_t>(it - keys.begin());
  return {offsets[i], offsets[i + 1]};
}

const EdgeletObject* EdgeletCodebook::FindObject(int obj_id) const {
  for (const EdgeletObject& o : objects)
    if (o.obj_id == obj_id) return &o;
  return nullptr;
}

namespace {

struct KeyedEntry {
  uint64_t key;
  uint32_t order;  // keeps the sort deterministic
  CodebookEntry entry;
};

}  // namespace

EdgeletCodebook TrainEdgeletCodebook(const std::vector<ObjectModel>& models, const Camera& camera,
                                     const EdgeletTrainOptions& options,
                                     EdgeletTrainSummary* summary, ProgressBar* progress) {
  options.Check();
  camera.Check("edgelet training camera");
  CASCADE_INPUT_CHECK(!models.empty(), "edgelet training: no models");
  CASCADE_INPUT_CHECK(models.size() <= 65535, "edgelet training: at most 65535 models");
  Timer timer;
  EdgeletCodebook book;
  book.camera = camera;
  book.options = options;
  const cv::Size size(camera.width, camera.height);
  const double scale = EdgeletImageScale(size);
  const double size_scale = std::hypot(camera.width, camera.height) / 800.0;
  Renderer renderer;
  std::vector<std::vector<Viewpoint>> views(models.size());
  for (size_t k = 0; k < models.size(); ++k) {
    renderer.AddModel(models[k]);
    views[k] = SampleObjectViewpoints(options.views, models[k]);
    CASCADE_INPUT_CHECK(views[k].size() * options.object_sizes.size() <= 65535,
                        "edgelet training: at most 65535 views per object");
  }
  EdgeletTrainSummary local;
  EdgeletTrainSummary& sum = summary ? *summary : local;
  sum = {};
  std::vector<KeyedEntry> all;
  const cv::Point anchor(static_cast<int>(std::lround(camera.cx())),
                         static_cast<int>(std::lround(camera.cy())));
  RenderOptions render;
  render.outputs = kRenderDepth | kRenderNormals | kRenderMask | kRenderColor;
  render.smooth_normals = false;
  // The colour image is the albedo (the mesh's vertex colours), unshaded.
  render.ambient = 1.0;
  render.diffuse = 0.0;
  ChamferTemplateOptions verify_edges = options.view_edges;
  verify_edges.max_points = options.verify_points;
  for (size_t k = 0; k < models.size(); ++k) {
    EdgeletObject object;
    object.obj_id = models[k].id;
    object.diameter = models[k].diameter;
    const int directions = static_cast<int>(views[k].size());
    const int nv = directions * static_cast<int>(options.object_sizes.size());
    object.views.resize(nv);
    std::vector<std::vector<Edgelet>> edgelets(nv);
#pragma omp parallel for schedule(dynamic, 1)
    for (int v = 0; v < nv; ++v) {
      EdgeletView& view = object.views[v];
      view.rotation = views[k][v % directions].rotation;
      view.distance =
          camera.fx() * models[k].diameter / (options.object_sizes[v / directions] * size_scale);
      const Rigid3d pose(view.rotation, Eigen::Vector3d(0, 0, view.distance));
      const Rendering r = renderer.Render(static_cast<int>(k), pose, camera, {}, render);
      const std::vector<EdgePoint> points = ExtractTemplateEdges(r, anchor, options.view_edges);
      OrientedEdges oriented;
      oriented.edges = cv::Mat(size, CV_8U, cv::Scalar(0));
      oriented.orientation = cv::Mat(size, CV_8U, cv::Scalar(255));
      for (const EdgePoint& p : points) {
        const cv::Point q(anchor.x + p.x, anchor.y + p.y);
        if (q.x < 0 || q.y < 0 || q.x >= size.width || q.y >= size.height) continue;
        oriented.edges.at<uint8_t>(q) = 255;
        oriented.orientation.at<uint8_t>(q) = p.orientation;
      }
      edgelets[v] =
          SampleEdgelets(oriented, options.edgelets.length * scale, options.edgelets.min_support,
                         options.edgelets.max_rms * scale, options.edgelets.max_edgelets);
      view.points = ExtractTemplateEdges(r, anchor, verify_edges);
      // Interior samples: inside the silhouette, interior_margin from its border and from every
      // model edge, on an even grid of about interior_points cells.
      {
        const int margin =
            std::max(1, static_cast<int>(std::lround(options.interior_margin * scale)));
        cv::Mat inside, near_edge;
        cv::erode(r.mask, inside, cv::Mat(), cv::Point(-1, -1), margin);
        cv::dilate(oriented.edges, near_edge, cv::Mat(), cv::Point(-1, -1), margin);
        inside &= ~near_edge;
        std::vector<cv::Point> pixels;
        cv::findNonZero(inside, pixels);
        cv::Mat hsv;
        cv::cvtColor(r.color, hsv, cv::COLOR_BGR2HSV);
        if (!pixels.empty()) {
          const double step = std::max(
              1.0, std::sqrt(static_cast<double>(pixels.size()) / options.interior_points));
          const int cell = std::max(1, static_cast<int>(std::ceil(step)));
          std::vector<uint8_t> taken;
          const int gw = size.width / cell + 1;
          taken.assign(static_cast<size_t>(gw) * (size.height / cell + 1), 0);
          for (const cv::Point& p : pixels) {
            uint8_t& t = taken[static_cast<size_t>(p.y / cell) * gw + p.x / cell];
            if (t) continue;
            t = 1;
            EdgePoint q;
            q.x = static_cast<int16_t>(p.x - anchor.x);
            q.y = static_cast<int16_t>(p.y - anchor.y);
            view.interior.push_back(q);
            const cv::Vec3b c = hsv.at<cv::Vec3b>(p);
            view.interior_color.push_back({c[0], c[1], c[2]});
          }
        }
      }
      view.edgelets = static_cast<int>(edgelets[v].size());
    }
    // Tracing runs in parallel inside; views one after another keep the order deterministic.
    for (int v = 0; v < nv; ++v) {
      const std::vector<Constellation> cs = TraceConstellations(
          edgelets[v], size, scale, options.tracing, /*enumerate=*/true, 0, nullptr);
      for (const Constellation& c : cs) {
        KeyedEntry e;
        e.key = ConstellationKey(edgelets[v], c, options.descriptor);
        e.order = static_cast<uint32_t>(all.size());
        e.entry.object = static_cast<uint16_t>(k);
        e.entry.view = static_cast<uint16_t>(v);
        for (int j = 0; j < c.size; ++j) {
          const cv::Point2f& p = edgelets[v][c.index[j]].mid;
          e.entry.mid[2 * j] = static_cast<int16_t>(std::lround(4 * (p.x - anchor.x)));
          e.entry.mid[2 * j + 1] = static_cast<int16_t>(std::lround(4 * (p.y - anchor.y)));
        }
        all.push_back(e);
      }
      sum.edgelets += static_cast<long long>(edgelets[v].size());
      sum.constellations += static_cast<long long>(cs.size());
      if (progress) progress->Advance();
    }
    sum.views += nv;
    book.objects.push_back(std::move(object));
  }
  std::sort(all.begin(), all.end(), [](const KeyedEntry& a, const KeyedEntry& b) {
    return a.key != b.key ? a.key < b.key : a.order < b.order;
  });
  book.offsets.push_back(0);
  for (size_t i = 0; i < all.size();) {
    size_t j = i;
    while (j < all.size() && all[j].key == all[i].key) ++j;
    if (static_cast<int>(j - i) <= options.max_bucket) {
      book.keys.push_back(all[i].key);
      for (size_t q = i; q < j; ++q) book.entries.push_back(all[q].entry);
      book.offsets.push_back(static_cast<uint32_t>(book.entries.size()));
    } else {
      ++sum.dropped_keys;
    }
    i = j;
  }
  sum.entries = static_cast<long long>(book.entries.size());
  sum.keys = static_cast<long long>(book.keys.size());
  sum.ms = timer.ElapsedMs();
  if (progress) progress->Finish();
  return book;
}

// ---------------------------------------------------------------------------------------
// The file

namespace {

constexpr BinaryFormat kCodebookFormat{"CSCEDGEL", 1, "edgelet codebook",
                                       "`cascade train --edgelets`",
                                       "retrain it with `cascade train --edgelets`"};

void WriteOptions(BinaryWriter& w, const EdgeletTrainOptions& o) {
  w.Pod<double>(o.views.view_step);
  w.Vector(o.object_sizes);
  w.Pod<double>(o.view_edges.crease_angle);
  w.Pod<double>(o.view_edges.depth_jump);
  w.Pod<double>(o.edgelets.canny.blur_sigma);
  w.Pod<double>(o.edgelets.canny.canny_low);
  w.Pod<double>(o.edgelets.canny.canny_high);
  w.String(o.edgelets.structured_model);
  w.Pod<double>(o.edgelets.structured_threshold);
  w.Pod<double>(o.edgelets.length);
  w.Pod<double>(o.edgelets.min_support);
  w.Pod<double>(o.edgelets.max_rms);
  w.Pod<int32_t>(o.edgelets.max_edgelets);
  w.Vector(o.tracing.path);
  w.Pod<double>(o.tracing.stripe_width);
  w.Pod<double>(o.tracing.min_distance);
  w.Pod<double>(o.tracing.max_distance);
  w.Pod<double>(o.tracing.alpha_step);
  w.Pod<double>(o.tracing.r_step);
  w.Pod<int32_t>(o.tracing.bounce);
  w.Pod<int32_t>(o.tracing.detect_bounce);
  w.Pod<int32_t>(o.tracing.traces);
  w.Pod<int32_t>(o.descriptor.phi_bins);
  w.Pod<double>(o.descriptor.delta_log_step);
  w.Pod<double>(o.descriptor.delta_log_max);
  w.Pod<int32_t>(o.verify_points);
  w.Pod<int32_t>(o.interior_points);
  w.Pod<double>(o.interior_margin);
  w.Pod<int32_t>(o.max_bucket);
}

EdgeletTrainOptions ReadOptions(BinaryReader& r) {
  EdgeletTrainOptions o;
  o.views = EdgeletTrainOptions::DefaultViews();
  o.views.view_step = r.Pod<double>();
  o.object_sizes = r.Vector<double>(8);
  o.view_edges.crease_angle = r.Pod<double>();
  o.view_edges.depth_jump = r.Pod<double>();
  o.edgelets.canny.blur_sigma = r.Pod<double>();
  o.edgelets.canny.canny_low = r.Pod<double>();
  o.edgelets.canny.canny_high = r.Pod<double>();
  o.edgelets.structured_model = r.String();
  o.edgelets.structured_threshold = r.Pod<double>();
  o.edgelets.length = r.Pod<double>();
  o.edgelets.min_support = r.Pod<double>();
  o.edgelets.max_rms = r.Pod<double>();
  o.edgelets.max_edgelets = r.Pod<int32_t>();
  o.tracing.path = r.Vector<double>(kMaxConstellation - 1);
  o.tracing.stripe_width = r.Pod<double>();
  o.tracing.min_distance = r.Pod<double>();
  o.tracing.max_distance = r.Pod<double>();
  o.tracing.alpha_step = r.Pod<double>();
  o.tracing.r_step = r.Pod<double>();
  o.tracing.bounce = r.Pod<int32_t>();
  o.tracing.detect_bounce = r.Pod<int32_t>();
  o.tracing.traces = r.Pod<int32_t>();
  o.descriptor.phi_bins = r.Pod<int32_t>();
  o.descriptor.delta_log_step = r.Pod<double>();
  o.descriptor.delta_log_max = r.Pod<double>();
  o.verify_points = r.Pod<int32_t>();
  o.interior_points = r.Pod<int32_t>();
  o.interior_margin = r.Pod<double>();
  o.max_bucket = r.Pod<int32_t>();
  return o;
}

}  // namespace

void WriteEdgeletCodebook(const std::filesystem::path& path, const EdgeletCodebook& book) {
  BinaryWriter w;
  WriteCamera(w, book.camera);
  WriteOptions(w, book.options);
  w.Pod<uint32_t>(static_cast<uint32_t>(book.objects.size()));
  for (const EdgeletObject& o : book.objects) {
    w.Pod<int32_t>(o.obj_id);
    w.Pod<double>(o.diameter);
    w.Pod<uint32_t>(static_cast<uint32_t>(o.views.size()));
    for (const EdgeletView& v : o.views) {
      w.Matrix3(v.rotation);
      w.Pod<double>(v.distance);
      w.Vector(v.points);
      w.Vector(v.interior);
      w.Vector(v.interior_color);
      w.Pod<int32_t>(v.edgelets);
    }
  }
  w.Vector(book.keys);
  w.Vector(book.offsets);
  w.Vector(book.entries);
  WriteBinaryFile(path, kCodebookFormat, w.buffer());
}

EdgeletCodebook ReadEdgeletCodebook(const std::filesystem::path& path) {
  const BinaryPayload payload = ReadBinaryFile(path, kCodebookFormat);
  BinaryReader r = payload.Reader();
  EdgeletCodebook book;
  book.camera = ReadCamera(r);
  try {
    book.camera.Check("camera");
  } catch (const InputError& e) {
    r.Fail(e.what());
  }
  book.options = ReadOptions(r);
  try {
    book.options.Check();
  } catch (const InputError& e) {
    r.Fail(std::string("options: ") + e.what());
  }
  const uint32_t num_objects = r.Pod<uint32_t>();
  if (num_objects == 0 || num_objects > 65535) r.Fail("object count out of range");
  for (uint32_t k = 0; k < num_objects; ++k) {
    EdgeletObject o;
    o.obj_id = r.Pod<int32_t>();
    o.diameter = r.Pod<double>();
    if (!(o.diameter > 0 && o.diameter < 1e5))
      r.Fail("object " + std::to_string(o.obj_id) + ": diameter out of range");
    const uint32_t nv = r.Pod<uint32_t>();
    if (nv == 0 || nv > 65535) r.Fail("view count out of range");
    o.views.resize(nv);
    for (EdgeletView& v : o.views) {
      v.rotation = r.Matrix3();
      v.distance = r.Pod<double>();
      if (!(v.distance > 0 && v.distance < 1e7)) r.Fail("a view's distance is out of range");
      if (!v.rotation.allFinite() ||
          (v.rotation.transpose() * v.rotation - Eigen::Matrix3d::Identity()).norm() > 1e-6)
        r.Fail("a view's rotation is not a rotation");
      v.points = r.Vector<EdgePoint>(2000);
      for (const EdgePoint& p : v.points)
        if (p.orientation >= kChamferOrientations) r.Fail("edge orientation out of range");
      v.interior = r.Vector<EdgePoint>(2000);
      v.interior_color = r.Vector<HsvColor>(2000);
      if (v.interior_color.size() != v.interior.size())
        r.Fail("a view's interior colours do not match its interior points");
      v.edgelets = r.Pod<int32_t>();
      if (v.edgelets < 0) r.Fail("a view's edgelet count is negative");
    }
    book.objects.push_back(std::move(o));
  }
  book.keys = r.Vector<uint64_t>();
  book.offsets = r.Vector<uint32_t>();
  book.entries = r.Vector<CodebookEntry>();
  if (!r.AtEnd()) r.Fail("bytes after the table");
  if (book.offsets.size() != book.keys.size() + 1 || book.offsets.front() != 0 ||
      book.offsets.back() != book.entries.size())
    r.Fail("table offsets do not match its keys and entries");
  for (size_t i = 0; i + 1 < book.offsets.size(); ++i)
    if (book.offsets[i] > book.offsets[i + 1]) r.Fail("table offsets not ascending");
  for (size_t i = 0; i + 1 < book.keys.size(); ++i)
    if (book.keys[i] >= book.keys[i + 1]) r.Fail("table keys not ascending");
  for (const CodebookEntry& e : book.entries)
    if (e.object >= book.objects.size() || e.view >= book.objects[e.object].views.size())
      r.Fail("an entry names an object or view that is not there");
  return book;
}

}  // namespace cascade
