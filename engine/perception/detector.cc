// The detection pipeline of Section III on PCL. The only translation unit
// with PCL's feature, keypoint, recognition and surface headers.
#include "engine/perception/detector.h"

#include <pcl/console/print.h>
#include <pcl/correspondence.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/rops_estimation.h>
#include <pcl/features/shot_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/recognition/cg/geometric_consistency.h>
#include <pcl/registration/transformation_estimation_svd.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/gp3.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <flann/flann.hpp>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <stdexcept>

#include "engine/core/atomic_file.h"
#include "engine/core/content_hash.h"
#include "engine/core/error.h"
#include "engine/perception/model_cloud.h"
#include "engine/perception/virtual_camera.h"

namespace cairn::perception {

KeypointMethod ParseKeypointMethod(const std::string& name) {
  if (name == "voxel") return KeypointMethod::kVoxel;
  if (name == "iss") return KeypointMethod::kIss;
  throw InputError("keypoint method '" + name + "' is not one of voxel, iss");
}

DescriptorMethod ParseDescriptorMethod(const std::string& name) {
  if (name == "fpfh") return DescriptorMethod::kFpfh;
  if (name == "shot") return DescriptorMethod::kShot;
  if (name == "rops") return DescriptorMethod::kRops;
  throw InputError("descriptor '" + name + "' is not one of fpfh, shot, rops");
}

const char* ToString(KeypointMethod method) {
  return method == KeypointMethod::kIss ? "iss" : "voxel";
}

const char* ToString(DescriptorMethod method) {
  switch (method) {
    case DescriptorMethod::kShot:
      return "shot";
    case DescriptorMethod::kRops:
      return "rops";
    default:
      return "fpfh";
  }
}

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

using XyzCloud = pcl::PointCloud<pcl::PointXYZ>;
using NormalCloud = pcl::PointCloud<pcl::Normal>;

XyzCloud::Ptr ToXyz(const std::vector<Eigen::Vector3f>& points) {
  XyzCloud::Ptr out(new XyzCloud);
  out->resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) (*out)[i].getVector3fMap() = points[i];
  out->width = static_cast<std::uint32_t>(points.size());
  out->height = 1;
  out->is_dense = true;
  return out;
}

/// Row-major descriptor matrix.
struct Descriptors {
  int dim = 0;
  std::vector<float> data;
  std::size_t rows() const { return dim ? data.size() / dim : 0; }
  const float* row(std::size_t i) const { return data.data() + i * dim; }
};

/// PCA normals at `radius`, turned towards `viewpoint`, or to agree with
/// `reference` normals where those are given.
NormalCloud::Ptr EstimateNormals(const XyzCloud::Ptr& cloud, double radius, int threads,
                                 const Eigen::Vector3f& viewpoint,
                                 const std::vector<Eigen::Vector3f>* reference) {
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimation(threads);
  estimation.setInputCloud(cloud);
  estimation.setRadiusSearch(radius);
  estimation.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  NormalCloud::Ptr normals(new NormalCloud);
  estimation.compute(*normals);
  for (std::size_t i = 0; i < normals->size(); ++i) {
    auto n = (*normals)[i].getNormalVector3fMap();
    if (!std::isfinite(n.x()) || !std::isfinite(n.y()) || !std::isfinite(n.z())) {
      // Too few neighbours: fall back to the reference or to the view ray.
      Eigen::Vector3f fallback =
          reference ? (*reference)[i] : Eigen::Vector3f(viewpoint - (*cloud)[i].getVector3fMap());
      if (fallback.norm() < 1e-9f) fallback = Eigen::Vector3f::UnitZ();
      n = fallback.normalized();
      (*normals)[i].curvature = 0.0f;
      continue;
    }
    if (reference && n.dot((*reference)[i]) < 0) n = -n;
  }
  return normals;
}

/// Keypoints as indices into `cloud`.
std::vector<int> ComputeKeypoints(const XyzCloud::Ptr& cloud,
                                  const pcl::KdTreeFLANN<pcl::PointXYZ>& tree,
                                  const DetectorOptions& options) {
  std::vector<int> indices;
  if (cloud->empty()) return indices;
  std::vector<Eigen::Vector3f> seeds;
  if (options.keypoints == KeypointMethod::kVoxel) {
    PointCloud points;
    points.points.reserve(cloud->size());
    for (const auto& p : *cloud) points.points.push_back(p.getVector3fMap());
    points.MarkUnorganized();
    seeds = VoxelDownsample(points, options.keypoint_voxel).points;
  } else {
    pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ> iss;
    pcl::search::KdTree<pcl::PointXYZ>::Ptr search(new pcl::search::KdTree<pcl::PointXYZ>);
    iss.setSearchMethod(search);
    iss.setSalientRadius(options.iss_salient_radius);
    iss.setNonMaxRadius(options.iss_non_max_radius);
    iss.setThreshold21(0.975);
    iss.setThreshold32(0.975);
    iss.setMinNeighbors(5);
    iss.setNumberOfThreads(options.threads);
    iss.setInputCloud(cloud);
    XyzCloud keypoints;
    iss.compute(keypoints);
    for (const auto& p : keypoints) seeds.push_back(p.getVector3fMap());
  }
  // Snap each seed to the nearest surface point: descriptors are computed at
  // points of the cloud, with their normals.
  std::vector<int> nn(1);
  std::vector<float> d2(1);
  std::set<int> unique;
  for (const auto& s : seeds) {
    pcl::PointXYZ q;
    q.getVector3fMap() = s;
    if (tree.nearestKSearch(q, 1, nn, d2) == 1) unique.insert(nn[0]);
  }
  indices.assign(unique.begin(), unique.end());
  return indices;
}

std::vector<pcl::Vertices> Triangulate(const XyzCloud::Ptr& cloud, const NormalCloud::Ptr& normals,
                                       double voxel) {
  pcl::PointCloud<pcl::PointNormal>::Ptr with_normals(new pcl::PointCloud<pcl::PointNormal>);
  with_normals->resize(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    (*with_normals)[i].getVector3fMap() = (*cloud)[i].getVector3fMap();
    (*with_normals)[i].getNormalVector3fMap() = (*normals)[i].getNormalVector3fMap();
  }
  pcl::search::KdTree<pcl::PointNormal>::Ptr tree(new pcl::search::KdTree<pcl::PointNormal>);
  tree->setInputCloud(with_normals);
  pcl::GreedyProjectionTriangulation<pcl::PointNormal> gp3;
  gp3.setSearchRadius(3.0 * voxel);
  gp3.setMu(2.5);
  gp3.setMaximumNearestNeighbors(60);
  gp3.setMaximumSurfaceAngle(M_PI / 4);
  gp3.setMinimumAngle(M_PI / 18);
  gp3.setMaximumAngle(2 * M_PI / 3);
  gp3.setNormalConsistency(true);
  gp3.setInputCloud(with_normals);
  gp3.setSearchMethod(tree);
  std::vector<pcl::Vertices> triangles;
  gp3.reconstruct(triangles);
  return triangles;
}

/// Descriptors at `keypoints` (indices into `surface`); `valid` marks rows
/// PCL could compute (SHOT and RoPS fail where the local frame is undefined).
Descriptors ComputeDescriptors(const XyzCloud::Ptr& surface, const NormalCloud::Ptr& normals,
                               const std::vector<int>& keypoints, const DetectorOptions& options,
                               std::vector<bool>* valid) {
  Descriptors out;
  valid->assign(keypoints.size(), false);
  if (keypoints.empty()) return out;
  pcl::IndicesPtr indices(new pcl::Indices(keypoints.begin(), keypoints.end()));
  pcl::search::KdTree<pcl::PointXYZ>::Ptr search(new pcl::search::KdTree<pcl::PointXYZ>);
  auto store = [&](const auto& features, int dim, auto&& histogram_of) {
    out.dim = dim;
    out.data.assign(keypoints.size() * dim, 0.0f);
    for (std::size_t i = 0; i < features.size() && i < keypoints.size(); ++i) {
      const float* h = histogram_of(features[i]);
      bool finite = true;
      double sum = 0.0;
      for (int k = 0; k < dim; ++k) {
        finite = finite && std::isfinite(h[k]);
        sum += std::abs(h[k]);
      }
      if (!finite || sum <= 0.0) continue;
      std::copy(h, h + dim, out.data.begin() + i * dim);
      (*valid)[i] = true;
    }
  };
  switch (options.descriptor) {
    case DescriptorMethod::kFpfh: {
      pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> estimation(
          options.threads);
      estimation.setInputCloud(surface);
      estimation.setIndices(indices);
      estimation.setInputNormals(normals);
      estimation.setSearchMethod(search);
      estimation.setRadiusSearch(options.descriptor_radius);
      pcl::PointCloud<pcl::FPFHSignature33> features;
      estimation.compute(features);
      store(features, 33, [](const pcl::FPFHSignature33& f) { return f.histogram; });
      break;
    }
    case DescriptorMethod::kShot: {
      pcl::SHOTEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> estimation(options.threads);
      estimation.setInputCloud(surface);
      estimation.setIndices(indices);
      estimation.setInputNormals(normals);
      estimation.setSearchMethod(search);
      estimation.setRadiusSearch(options.descriptor_radius);
      estimation.setLRFRadius(options.descriptor_radius);
      pcl::PointCloud<pcl::SHOT352> features;
      estimation.compute(features);
      store(features, 352, [](const pcl::SHOT352& f) { return f.descriptor; });
      break;
    }
    case DescriptorMethod::kRops: {
      const std::vector<pcl::Vertices> triangles =
          Triangulate(surface, normals, options.segmentation.voxel_size);
      if (triangles.empty()) return out;
      pcl::ROPSEstimation<pcl::PointXYZ, pcl::Histogram<135>> estimation;
      estimation.setInputCloud(surface);
      estimation.setIndices(indices);
      estimation.setSearchMethod(search);
      estimation.setRadiusSearch(options.descriptor_radius);
      estimation.setSupportRadius(static_cast<float>(options.descriptor_radius));
      estimation.setNumberOfPartitionBins(5);
      estimation.setNumberOfRotations(3);
      estimation.setTriangles(triangles);
      pcl::PointCloud<pcl::Histogram<135>> features;
      estimation.compute(features);
      store(features, 135, [](const pcl::Histogram<135>& f) { return f.histogram; });
      break;
    }
  }
  return out;
}

struct Model {
  std::string id;
  PointCloud surface;           // as given, or sampled from the mesh at Prepare
  geometry::TriangleMesh mesh;  // empty for a model added as a point cloud
  std::uint64_t input_key = 0;  // ContentHash of the points or the mesh as given
  bool prepared = false;
  // Dense surface (ICP target, explained-point test), with outward normals.
  XyzCloud::Ptr dense;
  std::vector<Eigen::Vector3f> dense_normals;
  // The same points for batched nearest-neighbour queries (ICP, scoring).
  std::shared_ptr<std::vector<float>> dense_data;
  std::shared_ptr<flann::Index<flann::L2_Simple<float>>> dense_index;
  // Working-resolution surface (features, model inlier ratio).
  XyzCloud::Ptr cloud;
  NormalCloud::Ptr normals;
  // A sparser surface (2 voxels) for the model inlier ratio.
  XyzCloud::Ptr sparse;
  // Keypoints (with a valid descriptor) and their descriptors.
  XyzCloud::Ptr keypoints;
  Descriptors descriptors;
  Eigen::AlignedBox3f box;  // of the dense surface, model frame
};

struct Hypothesis {
  int model = -1;
  Eigen::Isometry3d object_in_scene = Eigen::Isometry3d::Identity();  // T_CO
  double quick_score = 0.0;
};

struct Verified {
  int model = -1;
  Detection detection;
  int inliers = 0;  // explained segment points: the ranking score
};

struct Segment {
  std::vector<int> points;     // indices into objects
  std::vector<int> keypoints;  // indices into the scene keypoint list
  bool evaluated = false;
  std::vector<Verified> candidates;  // verified, best first
};

// ---- the prepared-model cache --------------------------------------------
// One file per model: magic, format version, the model's input key and the
// preparation key, its id, the arrays of the prepared model, and a checksum
// of everything before it; the descriptor index has a file of the same
// frame around FLANN's own serialisation. Floats are stored as they are in
// memory (little endian on every machine Cairn runs on), so a read model is
// bit-identical to the prepared one. The per-model kd-trees are rebuilt on
// load: they take milliseconds and are deterministic.

constexpr char kModelMagic[8] = {'C', 'A', 'I', 'R', 'N', 'P', 'M', '\0'};
// Bump when PrepareModel changes what it makes of the same input and options.
constexpr std::uint32_t kModelFormatVersion = 1;

std::uint64_t PointsKey(const PointCloud& cloud) {
  ContentHash hash;
  hash.Text("points");
  for (const auto& p : cloud.points) hash.Bytes(p.data(), 3 * sizeof(float));
  hash.Int(static_cast<long long>(cloud.normals.size()));
  for (const auto& n : cloud.normals) hash.Bytes(n.data(), 3 * sizeof(float));
  return hash.value();
}

std::uint64_t MeshKey(const geometry::TriangleMesh& mesh) {
  ContentHash hash;
  hash.Text("mesh");
  for (const auto& v : mesh.vertices) hash.Bytes(v.data(), 3 * sizeof(double));
  hash.Int(-1);
  for (const auto& f : mesh.faces) hash.Bytes(f.data(), 3 * sizeof(int));
  return hash.value();
}

/// Thrown by ModelReader for a file that is truncated or inconsistent.
struct CorruptModel : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class ModelWriter {
 public:
  ModelWriter() {
    Pod(kModelMagic);
    Pod(kModelFormatVersion);
  }
  template <typename T>
  void Pod(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  void Floats(const float* data, std::size_t count) {
    Pod<std::uint64_t>(count);
    bytes_.append(reinterpret_cast<const char*>(data), count * sizeof(float));
  }
  void Points(const XyzCloud& cloud) {
    std::vector<float> flat;
    flat.reserve(3 * cloud.size());
    for (const auto& p : cloud) flat.insert(flat.end(), {p.x, p.y, p.z});
    Floats(flat.data(), flat.size());
  }
  void Text(const std::string& text) {
    Pod<std::uint64_t>(text.size());
    bytes_ += text;
  }
  std::string Finish() {
    Pod<std::uint64_t>(ContentHash().Bytes(bytes_.data(), bytes_.size()).value());
    return std::move(bytes_);
  }

 private:
  std::string bytes_;
};

class ModelReader {
 public:
  explicit ModelReader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  T Pod() {
    T value;
    Take(&value, sizeof value);
    return value;
  }
  std::vector<float> Floats(std::size_t multiple_of) {
    const auto count = Pod<std::uint64_t>();
    if (count > (bytes_.size() - at_) / sizeof(float)) throw CorruptModel("it ends early");
    if (count % multiple_of != 0) throw CorruptModel("its arrays do not agree in size");
    std::vector<float> values(count);
    Take(values.data(), count * sizeof(float));
    return values;
  }
  XyzCloud::Ptr Points() {
    const std::vector<float> flat = Floats(3);
    XyzCloud::Ptr cloud(new XyzCloud);
    cloud->resize(flat.size() / 3);
    for (std::size_t i = 0; i < cloud->size(); ++i)
      (*cloud)[i].getVector3fMap() = Eigen::Vector3f(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]);
    cloud->width = static_cast<std::uint32_t>(cloud->size());
    cloud->height = 1;
    cloud->is_dense = true;
    return cloud;
  }
  std::string Text() {
    const auto size = Pod<std::uint64_t>();
    if (size > bytes_.size() - at_) throw CorruptModel("it ends early");
    std::string text = bytes_.substr(at_, size);
    at_ += size;
    return text;
  }
  /// What the file's frame says of it (and the reader is past its header).
  enum class Header { kOurs, kOtherVersion, kForeign };
  Header ReadHeader() {
    char magic[8];
    for (char& c : magic) c = Pod<char>();
    if (std::memcmp(magic, kModelMagic, sizeof magic) != 0) return Header::kForeign;
    return Pod<std::uint32_t>() == kModelFormatVersion ? Header::kOurs : Header::kOtherVersion;
  }
  /// Reads the checksum; throws CorruptModel unless it covers all before it
  /// and ends the file.
  void ReadChecksum() {
    const std::size_t body = at_;
    const auto checksum = Pod<std::uint64_t>();
    if (at_ != bytes_.size()) throw CorruptModel("it has bytes after its end");
    if (checksum != ContentHash().Bytes(bytes_.data(), body).value())
      throw CorruptModel("its checksum does not match");
  }

 private:
  void Take(void* out, std::size_t size) {
    if (size > bytes_.size() - at_) throw CorruptModel("it ends early");
    std::memcpy(out, bytes_.data() + at_, size);
    at_ += size;
  }
  const std::string& bytes_;
  std::size_t at_ = 0;
};

std::string SerializeModel(const Model& model, std::uint64_t preparation_key) {
  ModelWriter out;
  out.Pod(model.input_key);
  out.Pod(preparation_key);
  out.Text(model.id);
  out.Points(*model.dense);
  std::vector<float> flat;
  for (const auto& n : model.dense_normals) flat.insert(flat.end(), {n.x(), n.y(), n.z()});
  out.Floats(flat.data(), flat.size());
  out.Points(*model.cloud);
  flat.clear();
  for (const auto& n : *model.normals)
    flat.insert(flat.end(), {n.normal_x, n.normal_y, n.normal_z, n.curvature});
  out.Floats(flat.data(), flat.size());
  out.Points(*model.sparse);
  out.Points(*model.keypoints);
  out.Pod<std::int32_t>(model.descriptors.dim);
  out.Floats(model.descriptors.data.data(), model.descriptors.data.size());
  return out.Finish();
}

enum class CachedModel { kRead, kStale, kForeign, kCorrupt };

/// Reads `bytes` into `model`'s prepared fields when they are a model file
/// for this model's input and `preparation_key`. kStale: a Cairn model file
/// of another input, options or format version (rebuilt silently);
/// kForeign: not a Cairn model file; kCorrupt: damaged (`why` says how).
CachedModel DeserializeModel(const std::string& bytes, std::uint64_t preparation_key, Model& model,
                             std::string* why) {
  try {
    ModelReader in(bytes);
    const ModelReader::Header header = in.ReadHeader();
    if (header == ModelReader::Header::kForeign) return CachedModel::kForeign;
    if (header == ModelReader::Header::kOtherVersion) return CachedModel::kStale;
    if (in.Pod<std::uint64_t>() != model.input_key) return CachedModel::kStale;
    if (in.Pod<std::uint64_t>() != preparation_key) return CachedModel::kStale;
    if (in.Text() != model.id) throw CorruptModel("it names another model");
    XyzCloud::Ptr dense = in.Points();
    const std::vector<float> dense_normals = in.Floats(3);
    XyzCloud::Ptr cloud = in.Points();
    const std::vector<float> normals = in.Floats(4);
    XyzCloud::Ptr sparse = in.Points();
    XyzCloud::Ptr keypoints = in.Points();
    const auto dim = in.Pod<std::int32_t>();
    std::vector<float> descriptors = in.Floats(1);
    in.ReadChecksum();
    if (dense->empty() || dense_normals.size() != 3 * dense->size() || cloud->empty() ||
        normals.size() != 4 * cloud->size() || dim < 0 ||
        (dim == 0 ? !descriptors.empty()
                  : descriptors.size() != static_cast<std::size_t>(dim) * keypoints->size()))
      throw CorruptModel("its arrays do not agree in size");

    model.dense = dense;
    model.dense_normals.resize(dense->size());
    for (std::size_t i = 0; i < dense->size(); ++i)
      model.dense_normals[i] =
          Eigen::Vector3f(dense_normals[3 * i], dense_normals[3 * i + 1], dense_normals[3 * i + 2]);
    model.cloud = cloud;
    model.normals.reset(new NormalCloud);
    model.normals->resize(cloud->size());
    for (std::size_t i = 0; i < cloud->size(); ++i) {
      pcl::Normal& n = (*model.normals)[i];
      n.normal_x = normals[4 * i];
      n.normal_y = normals[4 * i + 1];
      n.normal_z = normals[4 * i + 2];
      n.curvature = normals[4 * i + 3];
    }
    model.sparse = sparse;
    model.keypoints = keypoints;
    model.descriptors.dim = dim;
    model.descriptors.data = std::move(descriptors);
    return CachedModel::kRead;
  } catch (const CorruptModel& e) {
    *why = e.what();
    return CachedModel::kCorrupt;
  }
}

}  // namespace

struct Detector::Impl {
  DetectorOptions options;
  std::vector<Model> models;
  bool prepared = false;

  void Add(Model model) {
    for (const Model& m : models) {
      if (m.id == model.id)
        throw std::invalid_argument("Detector::AddModel: model '" + model.id + "' added twice");
    }
    models.push_back(std::move(model));
    prepared = false;
  }
  // The descriptor database of all models: row r belongs to model owner[r].first, keypoint
  // owner[r].second.
  std::vector<std::pair<int, int>> owner;
  std::vector<float> database;
  std::unique_ptr<flann::KMeansIndex<flann::L2<float>>> index;
  int dim = 0;

  /// Descriptors of `keypoints` (indices into `cloud`, in the frame
  /// `to_model` maps to the model's) appended to the model's.
  void AddFeatures(Model& model, const XyzCloud::Ptr& cloud, const NormalCloud::Ptr& normals,
                   const std::vector<int>& keypoints, const Eigen::Isometry3f& to_model) const {
    std::vector<bool> valid;
    const Descriptors all = ComputeDescriptors(cloud, normals, keypoints, options, &valid);
    model.descriptors.dim = all.dim;
    for (std::size_t i = 0; i < keypoints.size(); ++i) {
      if (!valid[i]) continue;
      pcl::PointXYZ p;
      p.getVector3fMap() = to_model * (*cloud)[keypoints[i]].getVector3fMap();
      model.keypoints->push_back(p);
      model.descriptors.data.insert(model.descriptors.data.end(), all.row(i), all.row(i) + all.dim);
    }
  }

  /// The model's mesh rendered by the virtual camera from `model_views`
  /// directions (a Fibonacci sphere); each view is processed exactly like a
  /// scene (working voxel grid, normals towards the camera, keypoints,
  /// descriptors) and its keypoints are kept in the model frame.
  void AddViewFeatures(Model& model, const Eigen::Vector3f& centroid) const {
    const int views = options.model_views;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    const Eigen::Vector3d centre = centroid.cast<double>();
    // The sensor's focal length (the scene's sampling density) on an image
    // just big enough for the stone: most of a 640×480 frame would be empty.
    CameraIntrinsics intrinsics = options.sensor.intrinsics;
    double radius = 0.0;
    for (const auto& p : *model.dense)
      radius = std::max(radius, (p.getVector3fMap() - centroid).norm() * 1.0);
    const int size = std::min(
        640,
        2 * static_cast<int>(std::ceil(intrinsics.fx * radius / (options.view_distance - radius))) +
            16);
    intrinsics.width = intrinsics.height = size;
    intrinsics.cx = intrinsics.cy = 0.5 * (size - 1);
    for (int v = 0; v < views; ++v) {
      const double z = 1.0 - 2.0 * (v + 0.5) / views;
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      const Eigen::Vector3d direction(r * std::cos(golden * v), r * std::sin(golden * v), z);
      const Eigen::Vector3d eye = centre + options.view_distance * direction;
      const Eigen::Vector3d up =
          std::abs(direction.z()) > 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
      const VirtualCamera camera(intrinsics, LookAt(eye, centre, up));
      const PointCloud image =
          camera.Capture({PlacedMesh{&model.mesh, Eigen::Isometry3d::Identity(), 1}},
                         options.sensor.noise, options.seed * 1000003 + v);
      PointCloud in_model = RemoveNonFinite(Transformed(image, camera.pose()));
      if (in_model.empty()) continue;
      const PointCloud sub = VoxelDownsample(in_model, options.segmentation.voxel_size);
      if (static_cast<int>(sub.size()) < options.segmentation.min_cluster_points) continue;
      XyzCloud::Ptr cloud = ToXyz(sub.points);
      pcl::KdTreeFLANN<pcl::PointXYZ> tree;
      tree.setInputCloud(cloud);
      NormalCloud::Ptr normals = EstimateNormals(cloud, options.normal_radius, options.threads,
                                                 eye.cast<float>(), nullptr);
      const std::vector<int> keypoints = ComputeKeypoints(cloud, tree, options);
      AddFeatures(model, cloud, normals, keypoints, Eigen::Isometry3f::Identity());
    }
  }

  /// The search structures of a prepared model's dense surface (kd-trees,
  /// box): rebuilt for a model read from the cache, not stored.
  static void IndexModel(Model& model) {
    model.dense_data = std::make_shared<std::vector<float>>();
    model.dense_data->reserve(3 * model.dense->size());
    for (const auto& p : *model.dense)
      model.dense_data->insert(model.dense_data->end(), {p.x, p.y, p.z});
    model.dense_index = std::make_shared<flann::Index<flann::L2_Simple<float>>>(
        flann::Matrix<float>(model.dense_data->data(), model.dense->size(), 3),
        flann::KDTreeSingleIndexParams(15));
    model.dense_index->buildIndex();
    model.box = Eigen::AlignedBox3f();
    for (const auto& p : *model.dense) model.box.extend(p.getVector3fMap());
  }

  void PrepareModel(Model& model) {
    // A mesh model's surface, dense enough that the working-resolution
    // voxels are all filled.
    if (model.surface.empty()) {
      model.surface =
          SampleSurfaceWithSpacing(model.mesh, options.segmentation.voxel_size * 0.3, options.seed);
    }
    const double voxel = options.segmentation.voxel_size;
    const PointCloud dense = VoxelDownsample(model.surface, voxel * 0.5);
    model.dense = ToXyz(dense.points);
    const PointCloud coarse = VoxelDownsample(model.surface, voxel);
    model.cloud = ToXyz(coarse.points);
    model.sparse = ToXyz(VoxelDownsample(model.surface, 2.0 * voxel).points);
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
    for (const auto& p : coarse.points) centroid += p;
    centroid /= static_cast<float>(std::max<std::size_t>(1, coarse.size()));
    // Outward normals: from the given ones where the surface came with
    // normals, else pointing away from the centroid (fine for stones).
    std::vector<Eigen::Vector3f> reference = coarse.normals;
    if (!coarse.has_normals()) {
      reference.clear();
      for (const auto& p : coarse.points) reference.push_back((p - centroid).normalized());
    }
    // A viewpoint far away is never used where a reference exists.
    model.normals =
        EstimateNormals(model.cloud, options.normal_radius, options.threads, centroid, &reference);
    if (dense.has_normals()) {
      model.dense_normals = dense.normals;
    } else {
      std::vector<Eigen::Vector3f> dense_reference;
      for (const auto& p : dense.points) dense_reference.push_back((p - centroid).normalized());
      NormalCloud::Ptr n = EstimateNormals(model.dense, options.normal_radius, options.threads,
                                           centroid, &dense_reference);
      model.dense_normals.clear();
      for (const auto& q : *n) model.dense_normals.push_back(q.getNormalVector3fMap());
    }
    IndexModel(model);

    model.keypoints.reset(new XyzCloud);
    model.descriptors = Descriptors();
    if (options.model_views > 0 && !model.mesh.empty()) {
      AddViewFeatures(model, centroid);
    } else {
      pcl::KdTreeFLANN<pcl::PointXYZ> tree;
      tree.setInputCloud(model.cloud);
      std::vector<int> keypoints;
      if (options.keypoints == KeypointMethod::kVoxel && options.model_keypoint_voxel <= 0.0) {
        keypoints.resize(model.cloud->size());
        std::iota(keypoints.begin(), keypoints.end(), 0);
      } else {
        DetectorOptions model_options = options;
        if (options.model_keypoint_voxel > 0.0)
          model_options.keypoint_voxel = options.model_keypoint_voxel;
        keypoints = ComputeKeypoints(model.cloud, tree, model_options);
      }
      AddFeatures(model, model.cloud, model.normals, keypoints, Eigen::Isometry3f::Identity());
    }
    // The sampled surface is not needed once prepared (and is not cached).
    if (!model.mesh.empty()) model.surface = PointCloud();
    model.prepared = true;
  }

  /// What shapes a prepared model besides its input: every option
  /// PrepareModel reads (not `threads`: OpenMP splits work, not results).
  std::uint64_t PreparationKey() const {
    // A new member of these structs must be added below if it shapes the
    // prepared models (then bump nothing: the key changes by itself).
    static_assert(sizeof(DepthNoiseModel) == 104, "DepthNoiseModel changed: update the key");
    static_assert(sizeof(DetectorOptions) == 528, "DetectorOptions changed: update the key");
    ContentHash hash;
    hash.Int(kModelFormatVersion);
    hash.Int(static_cast<int>(options.keypoints)).Int(static_cast<int>(options.descriptor));
    hash.Double(options.segmentation.voxel_size).Int(options.segmentation.min_cluster_points);
    hash.Double(options.normal_radius).Double(options.keypoint_voxel);
    hash.Double(options.model_keypoint_voxel).Int(options.model_views);
    hash.Double(options.view_distance);
    hash.Double(options.sensor.intrinsics.fx).Double(options.sensor.intrinsics.fy);
    const DepthNoiseModel& noise = options.sensor.noise;
    hash.Int(noise.enabled ? 1 : 0);
    for (double v : {noise.depth_sigma_per_m2, noise.quantisation, noise.grazing_start_deg,
                     noise.grazing_end_deg, noise.edge_dropout, noise.edge_jump,
                     noise.random_dropout, noise.min_range, noise.max_range,
                     noise.depth_sigma_const, noise.lateral_sigma_px, noise.flying_pixels})
      hash.Double(v);
    hash.Double(options.iss_salient_radius).Double(options.iss_non_max_radius);
    hash.Double(options.descriptor_radius).Int(static_cast<long long>(options.seed));
    return hash.value();
  }

  /// Reads the model from `file` when that holds it, current; else returns
  /// false, with a warning in `warning` for a corrupt or foreign file.
  static bool ReadCachedModel(Model& model, const std::filesystem::path& file, std::uint64_t key,
                              std::string* warning) {
    std::error_code error;
    if (!std::filesystem::is_regular_file(file, error)) return false;
    std::string why;
    CachedModel cached = CachedModel::kCorrupt;
    try {
      cached = DeserializeModel(ReadFile(file), key, model, &why);
    } catch (const InputError& e) {
      why = e.what();
    }
    if (cached == CachedModel::kForeign)
      *warning = "model cache '" + file.string() + "' is not a Cairn model file; rebuilding it";
    if (cached == CachedModel::kCorrupt)
      *warning = "model cache '" + file.string() + "' is corrupt (" + why + "); rebuilding it";
    if (cached != CachedModel::kRead) return false;
    IndexModel(model);
    model.prepared = true;
    return true;
  }

  PreparationReport Prepare(const PrepareOptions& how = {}) {
    const auto start = Clock::now();
    PreparationReport report;
    report.models = static_cast<int>(models.size());
    if (prepared) return report;
    const std::uint64_t key = PreparationKey();
    std::filesystem::path folder;
    if (!how.cache.empty()) {
      folder = how.cache / ("detector-" + HexKey(key));
      std::error_code error;
      std::filesystem::create_directories(folder, error);
      if (error) {
        report.warnings.push_back("model cache '" + folder.string() + "' cannot be created (" +
                                  error.message() + "); preparing without it");
        folder.clear();
      }
    }
    const auto file_of = [&](const Model& model) { return folder / (model.id + ".model"); };
    // Cached models are read in parallel (files and kd-trees are
    // independent); the others are prepared one by one, each with all the
    // threads, and written.
    if (!folder.empty()) {
      std::vector<std::string> warnings(models.size());
      tbb::parallel_for(std::size_t{0}, models.size(), [&](std::size_t m) {
        if (!models[m].prepared) ReadCachedModel(models[m], file_of(models[m]), key, &warnings[m]);
      });
      for (std::size_t m = 0; m < models.size(); ++m) {
        if (!warnings[m].empty()) report.warnings.push_back(warnings[m]);
        if (models[m].prepared) ++report.loaded;
      }
    }
    int done = 0;
    for (Model& model : models) {
      if (!model.prepared) {
        PrepareModel(model);
        ++report.prepared;
        if (!folder.empty()) {
          try {
            WriteFileAtomically(file_of(model), SerializeModel(model, key));
            ++report.written;
          } catch (const InputError& e) {
            report.warnings.push_back(std::string(e.what()) + " (the model cache is not written)");
          }
        }
      }
      if (how.progress) how.progress(++done, report.models, model.id);
    }
    BuildDescriptorIndex(folder, key, report);
    prepared = true;
    report.seconds = Seconds(start);
    return report;
  }

  /// The descriptor database of all models and its search index: read from
  /// `folder` when it holds the index of these very models, else built (a
  /// hierarchical k-means over ~4000 rows a model takes seconds) and written
  /// there, replacing the index of another set of models.
  void BuildDescriptorIndex(const std::filesystem::path& folder, std::uint64_t preparation_key,
                            PreparationReport& report) {
    owner.clear();
    database.clear();
    dim = 0;
    ContentHash models_key;
    models_key.Int(static_cast<long long>(preparation_key));
    for (std::size_t m = 0; m < models.size(); ++m) {
      models_key.Text(models[m].id).Int(static_cast<long long>(models[m].input_key));
      const Descriptors& d = models[m].descriptors;
      if (d.rows() == 0) continue;
      dim = d.dim;
      for (std::size_t r = 0; r < d.rows(); ++r)
        owner.emplace_back(static_cast<int>(m), static_cast<int>(r));
      database.insert(database.end(), d.data.begin(), d.data.end());
    }
    index.reset();
    if (owner.empty()) return;
    flann::Matrix<float> matrix(database.data(), owner.size(), dim);
    // Hierarchical k-means, seeded: FLANN's randomized kd-trees shuffle
    // with std::random_device, which made the same scene give different
    // detections run to run. k-means++ centres draw from std::rand, which
    // flann::seed_random seeds.
    index = std::make_unique<flann::KMeansIndex<flann::L2<float>>>(
        matrix, flann::KMeansIndexParams(32, 11, flann::FLANN_CENTERS_KMEANSPP));
    if (folder.empty()) {
      flann::seed_random(static_cast<unsigned>(options.seed));
      index->buildIndex();
      return;
    }
    const std::filesystem::path file = folder / ("descriptors-" + models_key.Hex() + ".index");
    std::error_code error;
    if (std::filesystem::is_regular_file(file, error)) {
      std::string why;
      try {
        const CachedModel cached = LoadIndex(ReadFile(file), models_key.value(), *index, &why);
        if (cached == CachedModel::kRead) return;
        if (cached == CachedModel::kForeign)
          report.warnings.push_back("model cache '" + file.string() +
                                    "' is not a Cairn model file; rebuilding it");
        if (cached == CachedModel::kCorrupt)
          report.warnings.push_back("model cache '" + file.string() + "' is corrupt (" + why +
                                    "); rebuilding it");
      } catch (const std::exception& e) {  // InputError, flann::FLANNException
        report.warnings.push_back("model cache '" + file.string() + "' cannot be read (" +
                                  e.what() + "); rebuilding it");
      }
      index = std::make_unique<flann::KMeansIndex<flann::L2<float>>>(
          matrix, flann::KMeansIndexParams(32, 11, flann::FLANN_CENTERS_KMEANSPP));
    }
    flann::seed_random(static_cast<unsigned>(options.seed));
    index->buildIndex();
    try {
      WriteFileAtomically(file, SaveIndex(*index, models_key.value()));
      ++report.written;
      // The index of the library as it was before is of no further use.
      for (const auto& entry : std::filesystem::directory_iterator(folder, error)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("descriptors-", 0) == 0 && entry.path() != file)
          std::filesystem::remove(entry.path(), error);
      }
    } catch (const InputError& e) {
      report.warnings.push_back(std::string(e.what()) + " (the model cache is not written)");
    }
  }

  /// The index's FLANN serialisation behind a header and a checksum: FLANN
  /// itself trusts the sizes it reads, so only an intact file reaches it.
  static std::string SaveIndex(flann::KMeansIndex<flann::L2<float>>& index, std::uint64_t key) {
    char* buffer = nullptr;
    std::size_t size = 0;
    FILE* stream = open_memstream(&buffer, &size);
    if (stream == nullptr) throw InputError("cannot serialise the descriptor index");
    index.saveIndex(stream);
    std::fclose(stream);
    ModelWriter out;
    out.Pod(key);
    out.Text(std::string(buffer, size));
    std::free(buffer);
    return out.Finish();
  }

  /// Loads the index from `bytes` (kRead), or says why not as
  /// DeserializeModel does (the key is in the file's name, so another key
  /// is damage); throws for a file FLANN refuses.
  static CachedModel LoadIndex(const std::string& bytes, std::uint64_t key,
                               flann::KMeansIndex<flann::L2<float>>& index, std::string* why) {
    std::string flann_bytes;
    try {
      ModelReader in(bytes);
      const ModelReader::Header header = in.ReadHeader();
      if (header == ModelReader::Header::kForeign) return CachedModel::kForeign;
      if (header == ModelReader::Header::kOtherVersion) return CachedModel::kStale;
      if (in.Pod<std::uint64_t>() != key) throw CorruptModel("it is of other models");
      flann_bytes = in.Text();
      in.ReadChecksum();
    } catch (const CorruptModel& e) {
      *why = e.what();
      return CachedModel::kCorrupt;
    }
    FILE* stream = fmemopen(flann_bytes.data(), flann_bytes.size(), "rb");
    if (stream == nullptr) throw InputError("cannot open the descriptor index in memory");
    try {
      index.loadIndex(stream);
    } catch (...) {
      std::fclose(stream);
      throw;
    }
    std::fclose(stream);
    return CachedModel::kRead;
  }

  std::vector<std::pair<std::string, Eigen::Isometry3d>> truth;  // diagnostics only

  /// Diagnostics: rotation (deg) and model-centre distance (mm) of `pose` from the truth.
  std::string TruthError(int model_index, const Eigen::Isometry3d& pose) const {
    for (const auto& [id, true_pose] : truth) {
      if (id != models[model_index].id) continue;
      const Eigen::Vector3d centre = models[model_index].box.center().cast<double>();
      const double rotation =
          Eigen::AngleAxisd(pose.linear().transpose() * true_pose.linear()).angle() * 180 / M_PI;
      char text[64];
      std::snprintf(text, sizeof text, "[TRUE err %.1f deg %.1f mm]", rotation,
                    1000 * (pose * centre - true_pose * centre).norm());
      return text;
    }
    return "";
  }

  // ---- per scene ----
  const PointCloud* image = nullptr;             // the organized scene, for the free-space test
  std::vector<Eigen::Vector3f> image_in_sensor;  // its points in the sensor frame
  std::array<double, 4> projection{};            // fx, cx, fy, cy fitted to it
  bool projection_valid = false;
  PointCloud objects;
  XyzCloud::Ptr objects_xyz;
  NormalCloud::Ptr objects_normals;
  pcl::KdTreeFLANN<pcl::PointXYZ> objects_tree;
  std::vector<int> scene_keypoints;  // indices into objects
  Descriptors scene_descriptors;
  std::vector<bool> scene_valid;

  /// ICP (point-to-plane) of `points` (scene) onto the model, in three
  /// stages of shrinking correspondence distance; returns T_CO. Uses at most
  /// `max_points` of them, spread evenly.
  Eigen::Isometry3d Refine(const std::vector<Eigen::Vector3f>& all_points, const Model& model,
                           Eigen::Isometry3d object_in_scene, std::size_t max_points,
                           int iterations) const {
    const std::size_t stride =
        std::max<std::size_t>(1, all_points.size() / std::max<std::size_t>(1, max_points));
    std::vector<Eigen::Vector3f> sample;
    for (std::size_t k = 0; k < all_points.size(); k += stride) sample.push_back(all_points[k]);
    Eigen::Isometry3d scene_to_model = object_in_scene.inverse();
    std::vector<Eigen::Vector3d> in_model(sample.size());
    std::vector<float> queries(3 * sample.size());
    std::vector<int> nn;
    std::vector<float> d2;
    const double stages[3] = {options.icp_max_distance, options.icp_max_distance * 0.5,
                              options.icp_max_distance * 0.3};
    const int per_stage = std::max(1, iterations / 3);
    for (double max_distance : stages) {
      const float max_d2 = static_cast<float>(max_distance * max_distance);
      for (int iteration = 0; iteration < per_stage; ++iteration) {
        for (std::size_t k = 0; k < sample.size(); ++k) {
          in_model[k] = scene_to_model * sample[k].cast<double>();
          for (int c = 0; c < 3; ++c) queries[3 * k + c] = static_cast<float>(in_model[k][c]);
        }
        NearestDense(model, queries, nn, d2);
        Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
        int used = 0;
        for (std::size_t k = 0; k < sample.size(); ++k) {
          if (nn[k] < 0 || d2[k] > max_d2) continue;
          const Eigen::Vector3d& q = in_model[k];
          const Eigen::Vector3d n = model.dense_normals[nn[k]].cast<double>();
          const Eigen::Vector3d m = (*model.dense)[nn[k]].getVector3fMap().cast<double>();
          const double r = n.dot(q - m);
          Eigen::Matrix<double, 6, 1> j;
          j.head<3>() = q.cross(n);
          j.tail<3>() = n;
          a.noalias() += j * j.transpose();
          b.noalias() += j * r;
          ++used;
        }
        if (used < 12) return scene_to_model.inverse();
        const Eigen::Matrix<double, 6, 1> x = a.ldlt().solve(-b);
        if (!x.allFinite()) return scene_to_model.inverse();
        Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
        const double angle = x.head<3>().norm();
        if (angle > 1e-12)
          delta.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
        delta.translation() = x.tail<3>();
        scene_to_model = delta * scene_to_model;
        // Converged: 0.006° and 10 µm are far below what verification or
        // placement can tell (was 1e-5 / 1 µm: bench medians 0.49 → 0.47 s a
        // scene, same recall and errors).
        if (angle < 1e-4 && x.tail<3>().norm() < 1e-5) break;
      }
    }
    Eigen::Isometry3d result = scene_to_model.inverse();
    result.linear() = Eigen::Quaterniond(result.linear()).normalized().toRotationMatrix();
    return result;
  }

  /// The nearest dense model point of each query (model frame, x y z
  /// interleaved): index (-1 for none) and squared distance. One FLANN call
  /// for all: called per point, FLANN's per-call OpenMP region and
  /// allocations cost more than the search.
  static void NearestDense(const Model& model, std::vector<float>& queries, std::vector<int>& index,
                           std::vector<float>& d2) {
    const std::size_t n = queries.size() / 3;
    index.assign(n, -1);
    d2.assign(n, std::numeric_limits<float>::infinity());
    if (n == 0 || !model.dense_index) return;
    flann::Matrix<float> q(queries.data(), n, 3);
    flann::Matrix<int> i(index.data(), n, 1);
    flann::Matrix<float> d(d2.data(), n, 1);
    flann::SearchParams params(-1, 0.0f, false);
    params.cores = 1;
    model.dense_index->knnSearch(q, i, d, 1, params);
  }

  /// How many of `points` lie within inlier_distance of the model at `object_in_scene`.
  int CountInliers(const std::vector<Eigen::Vector3f>& points, const Model& model,
                   const Eigen::Isometry3d& object_in_scene, double distance) const {
    const Eigen::Isometry3f scene_to_model = object_in_scene.inverse().cast<float>();
    const float inlier2 = static_cast<float>(distance * distance);
    std::vector<float> queries(3 * points.size());
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector3f q = scene_to_model * points[k];
      for (int c = 0; c < 3; ++c) queries[3 * k + c] = q[c];
    }
    std::vector<int> nn;
    std::vector<float> d2;
    NearestDense(model, queries, nn, d2);
    int inliers = 0;
    for (std::size_t k = 0; k < points.size(); ++k) inliers += nn[k] >= 0 && d2[k] <= inlier2;
    return inliers;
  }

  /// Fitness, RMSE and inlier ratio of the model at `object_in_scene` for the segment.
  Verified Evaluate(const std::vector<Eigen::Vector3f>& points, int model_index,
                    const Eigen::Isometry3d& object_in_scene) const {
    const Model& model = models[model_index];
    Verified v;
    v.model = model_index;
    v.detection.stone_id = model.id;
    v.detection.pose = object_in_scene;
    const double inlier = options.inlier_distance;
    const Eigen::Isometry3d scene_to_model = object_in_scene.inverse();
    Eigen::AlignedBox3f region = model.box;
    const float margin = static_cast<float>(options.segmentation.voxel_size);
    region.min().array() -= margin;
    region.max().array() += margin;
    std::vector<float> queries;
    for (const Eigen::Vector3f& p : points) {
      const Eigen::Vector3f q = (scene_to_model * p.cast<double>()).cast<float>();
      if (region.contains(q)) queries.insert(queries.end(), {q.x(), q.y(), q.z()});
    }
    std::vector<int> nn;
    std::vector<float> d2;
    NearestDense(model, queries, nn, d2);
    const int in_region = static_cast<int>(nn.size());
    int inliers = 0;
    double sum2 = 0.0;
    for (std::size_t k = 0; k < nn.size(); ++k) {
      if (nn[k] >= 0 && d2[k] <= inlier * inlier) {
        ++inliers;
        sum2 += d2[k];
      }
    }
    nn.resize(1);
    d2.resize(1);
    v.inliers = inliers;
    v.detection.fitness = in_region > 0 ? static_cast<double>(inliers) / in_region : 0.0;
    v.detection.inlier_rmse = inliers > 0 ? std::sqrt(sum2 / inliers) : 0.0;
    // The paper's verification: the share of the model that the scene shows.
    // A model point counts when the scene has a point within the working
    // resolution of it and its distance along the scene normal is an inlier.
    const Eigen::Isometry3f to_scene = object_in_scene.cast<float>();
    const float near2 = static_cast<float>(std::pow(1.5 * options.segmentation.voxel_size, 2));
    int explained = 0;
    for (const auto& p : *model.sparse) {
      pcl::PointXYZ query;
      query.getVector3fMap() = to_scene * p.getVector3fMap();
      if (objects_tree.nearestKSearch(query, 1, nn, d2) != 1 || d2[0] > near2) continue;
      const Eigen::Vector3f n = (*objects_normals)[nn[0]].getNormalVector3fMap();
      if (std::abs(n.dot(query.getVector3fMap() - objects.points[nn[0]])) <= inlier) ++explained;
    }
    v.detection.inlier_ratio =
        model.sparse->empty() ? 0.0 : static_cast<double>(explained) / model.sparse->size();
    v.detection.free_space_violation = FreeSpaceViolation(model, object_in_scene);
    return v;
  }

  /// Free space: the share of the model's points (10 mm grid) that the
  /// camera saw through, i.e. whose pixel of the organized scene holds a
  /// surface more than free_space_margin behind them (the nearest of a 3×3
  /// window, so that silhouettes are forgiven). 0 for unorganized scenes.
  double FreeSpaceViolation(const Model& model, const Eigen::Isometry3d& object_in_scene) const {
    if (!image || !projection_valid) return 0.0;
    const Eigen::Isometry3f to_sensor =
        (image->sensor_pose.inverse() * object_in_scene).cast<float>();
    const int width = image->width, height = image->height;
    int tested = 0, violated = 0;
    for (const auto& q : *model.sparse) {
      const Eigen::Vector3f p = to_sensor * q.getVector3fMap();
      if (!(p.z() > 0.0f)) continue;
      const int u = static_cast<int>(std::lround(projection[0] * p.x() / p.z() + projection[1]));
      const int v = static_cast<int>(std::lround(projection[2] * p.y() / p.z() + projection[3]));
      if (u < 1 || v < 1 || u >= width - 1 || v >= height - 1) continue;
      float nearest = std::numeric_limits<float>::infinity();
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const Eigen::Vector3f& o = image_in_sensor[(v + dv) * width + (u + du)];
          if (std::isfinite(o.z())) nearest = std::min(nearest, o.z());
        }
      }
      if (!std::isfinite(nearest)) continue;  // no return there: unknown
      ++tested;
      if (p.z() < nearest - options.free_space_margin) ++violated;
    }
    return tested > 0 ? static_cast<double>(violated) / tested : 0.0;
  }

  /// The pinhole projection of an organized cloud, fitted to its points:
  /// u = fx·x/z + cx, v = fy·y/z + cy (least squares over a grid of pixels).
  void FitProjection(const PointCloud& scene) {
    projection_valid = false;
    image = nullptr;
    if (!scene.organized() || scene.width < 3 || scene.height < 3) return;
    const Eigen::Isometry3f to_sensor = scene.sensor_pose.inverse().cast<float>();
    image_in_sensor.resize(scene.size());
    for (std::size_t i = 0; i < scene.size(); ++i)
      image_in_sensor[i] = std::isfinite(scene.points[i].z())
                               ? Eigen::Vector3f(to_sensor * scene.points[i])
                               : scene.points[i];
    Eigen::Matrix2d au = Eigen::Matrix2d::Zero(), av = Eigen::Matrix2d::Zero();
    Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
    int used = 0;
    for (int v = 0; v < scene.height; v += 4) {
      for (int u = 0; u < scene.width; u += 4) {
        const Eigen::Vector3f& p = image_in_sensor[v * scene.width + u];
        if (!p.allFinite() || !(p.z() > 0.0f)) continue;
        const Eigen::Vector2d xu(p.x() / p.z(), 1.0), yv(p.y() / p.z(), 1.0);
        au += xu * xu.transpose();
        bu += xu * u;
        av += yv * yv.transpose();
        bv += yv * v;
        ++used;
      }
    }
    if (used < 100) return;
    const Eigen::Vector2d fu = au.ldlt().solve(bu), fv = av.ldlt().solve(bv);
    if (!fu.allFinite() || !fv.allFinite() || !(fu[0] > 0) || !(fv[0] > 0)) return;
    projection = {fu[0], fu[1], fv[0], fv[1]};
    image = &scene;
    projection_valid = true;
  }

  /// options.max_rmse for options.sensor (see its comment).
  double MaxRmse() const {
    constexpr double kFarStones = 0.9;  // m: the farthest stones of the scenes' views
    const auto axial = [](const DepthNoiseModel& noise) {
      return noise.enabled
                 ? noise.depth_sigma_const + noise.depth_sigma_per_m2 * kFarStones * kFarStones
                 : 0.0;
    };
    const double shift = axial(options.sensor.noise) - axial(DepthNoiseModel());
    return std::max(options.max_rmse + shift, 0.5 * options.max_rmse);
  }

  bool Accept(const Verified& v) const {
    return v.detection.free_space_violation <= options.max_free_space_violation &&
           v.detection.inlier_ratio >= options.min_inlier_ratio &&
           v.detection.fitness >= options.min_fitness && v.detection.inlier_rmse <= MaxRmse() &&
           v.inliers >= options.segmentation.min_cluster_points &&
           !(v.detection.inlier_ratio < options.marginal_ratio * options.min_inlier_ratio &&
             v.detection.fitness < options.marginal_fitness);
  }

  /// Matching, grouping, ICP and verification of one segment against the
  /// models not yet found.
  void EvaluateSegment(Segment& segment, const std::vector<bool>& used,
                       DetectionTimings& timings) const {
    segment.evaluated = true;
    segment.candidates.clear();
    if (!index || segment.keypoints.empty()) return;
    auto start = Clock::now();
    // Descriptor-space nearest neighbours of each keypoint over all models.
    const int k = std::max(1, options.neighbours);
    std::vector<float> queries;
    std::vector<int> query_keypoint;
    for (int kp : segment.keypoints) {
      if (!scene_valid[kp]) continue;
      queries.insert(queries.end(), scene_descriptors.row(kp), scene_descriptors.row(kp) + dim);
      query_keypoint.push_back(kp);
    }
    if (query_keypoint.empty()) return;
    std::vector<int> nn_index(query_keypoint.size() * k);
    std::vector<float> nn_dist(query_keypoint.size() * k);
    flann::Matrix<float> query_matrix(queries.data(), query_keypoint.size(), dim);
    flann::Matrix<int> index_matrix(nn_index.data(), query_keypoint.size(), k);
    flann::Matrix<float> dist_matrix(nn_dist.data(), query_keypoint.size(), k);
    flann::SearchParams params(128);
    params.cores = 1;
    index->knnSearch(query_matrix, index_matrix, dist_matrix, k, params);

    // Scene keypoints of this segment as a cloud; correspondences per model.
    XyzCloud::Ptr scene_kp(new XyzCloud);
    for (int kp : query_keypoint) scene_kp->push_back((*objects_xyz)[scene_keypoints[kp]]);
    // Every neighbour becomes a correspondence for grouping; a model gets at
    // most one vote per scene keypoint, so one repetitive patch cannot
    // outvote the rest.
    std::map<int, pcl::CorrespondencesPtr> per_model;
    std::map<int, int> vote_count;
    for (std::size_t q = 0; q < query_keypoint.size(); ++q) {
      std::set<int> voted;
      for (int j = 0; j < k; ++j) {
        const int row = nn_index[q * k + j];
        if (row < 0 || row >= static_cast<int>(owner.size())) continue;
        const int m = owner[row].first;
        if (used[m]) continue;
        auto& list = per_model[m];
        if (!list) list.reset(new pcl::Correspondences);
        list->emplace_back(owner[row].second, static_cast<int>(q), nn_dist[q * k + j]);
        if (voted.insert(m).second) ++vote_count[m];
      }
    }
    // Rank models by how far their votes exceed what their share of the
    // database would draw by chance (big models would otherwise win every
    // segment): z = (votes - expected) / sqrt(expected).
    std::vector<std::pair<double, int>> votes;  // (z, model)
    for (const auto& entry : vote_count) {
      const double share =
          static_cast<double>(models[entry.first].descriptors.rows()) / owner.size();
      const double expected =
          std::max(1e-9, query_keypoint.size() * (1.0 - std::pow(1.0 - share, k)));
      votes.emplace_back((entry.second - expected) / std::sqrt(expected), entry.first);
    }
    std::sort(votes.begin(), votes.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    if (options.log && !truth.empty()) {
      for (const auto& [id, true_pose] : truth) {
        int mi = -1;
        for (std::size_t m = 0; m < models.size(); ++m)
          if (models[m].id == id) mi = static_cast<int>(m);
        if (mi < 0 || used[mi]) continue;
        const int covered = CountInliers(
            [&] {
              std::vector<Eigen::Vector3f> p;
              for (int i : segment.points) p.push_back(objects.points[i]);
              return p;
            }(),
            models[mi], true_pose, options.inlier_distance);
        if (covered * 10 < static_cast<int>(segment.points.size())) continue;
        int rank = -1;
        for (std::size_t v = 0; v < votes.size(); ++v)
          if (votes[v].second == mi) rank = static_cast<int>(v);
        int total = 0, correct = 0;
        if (per_model.count(mi)) {
          for (const auto& c : *per_model.at(mi)) {
            ++total;
            const Eigen::Vector3d mp =
                true_pose * (*models[mi].keypoints)[c.index_query].getVector3fMap().cast<double>();
            if ((mp - (*scene_kp)[c.index_match].getVector3fMap().cast<double>()).norm() < 0.01)
              ++correct;
          }
        }
        std::fprintf(stderr,
                     "TRUTH %s covers %d of %zu segment points; vote rank %d; correspondences %d, "
                     "%d right within 1 cm\n",
                     id.c_str(), covered, segment.points.size(), rank, total, correct);
      }
    }
    if (static_cast<int>(votes.size()) > options.candidate_models)
      votes.resize(options.candidate_models);

    // Segment points for refinement and scoring, at most a few hundred.
    std::vector<Eigen::Vector3f> points, few;
    {
      const std::size_t stride = std::max<std::size_t>(1, segment.points.size() / 1500);
      for (std::size_t i = 0; i < segment.points.size(); i += stride)
        points.push_back(objects.points[segment.points[i]]);
      const std::size_t few_stride = std::max<std::size_t>(1, points.size() / 200);
      for (std::size_t i = 0; i < points.size(); i += few_stride) few.push_back(points[i]);
    }

    // Geometric consistency grouping → transforms; rank them by how many of
    // the segment's points land near the model.
    std::vector<std::vector<Hypothesis>> per_vote(votes.size());
#pragma omp parallel for num_threads(std::max(1, options.threads)) schedule(dynamic)
    for (int vi = 0; vi < static_cast<int>(votes.size()); ++vi) {
      const auto& vote = votes[vi];
      const Model& model = models[vote.second];
      pcl::CorrespondencesPtr correspondences = per_model.at(vote.second);
      if (static_cast<int>(correspondences->size()) > options.max_correspondences) {
        std::partial_sort(
            correspondences->begin(), correspondences->begin() + options.max_correspondences,
            correspondences->end(), [](const pcl::Correspondence& a, const pcl::Correspondence& b) {
              return a.distance < b.distance;
            });
        correspondences->resize(options.max_correspondences);
      }
      pcl::GeometricConsistencyGrouping<pcl::PointXYZ, pcl::PointXYZ> grouping;
      grouping.setGCSize(options.gc_size);
      grouping.setGCThreshold(options.gc_threshold);
      grouping.setInputCloud(model.keypoints);
      grouping.setSceneCloud(scene_kp);
      grouping.setModelSceneCorrespondences(correspondences);
      std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> transforms;
      std::vector<pcl::Correspondences> groups;
      grouping.recognize(transforms, groups);
      // The largest groups first, each one's transform re-estimated by least
      // squares over all of its correspondences: the grouping returns the
      // model of its RANSAC's best 3-point sample, often several degrees off.
      // (Keeping only the 4 largest groups lost 4 of 101 stones on the
      // benchmark: in merged segments the right group is often a small one.)
      std::vector<std::size_t> order(transforms.size());
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return groups[a].size() > groups[b].size();
      });
      pcl::registration::TransformationEstimationSVD<pcl::PointXYZ, pcl::PointXYZ> svd;
      int kept = 0;
      for (std::size_t g : order) {
        if (options.groups_per_model > 0 && kept >= options.groups_per_model) break;
        if (groups[g].size() < 3) continue;
        Eigen::Matrix4f transform = transforms[g];
        svd.estimateRigidTransformation(*model.keypoints, *scene_kp, groups[g], transform);
        if (!transform.allFinite()) transform = transforms[g];
        if (!transform.allFinite()) continue;
        Hypothesis h;
        h.model = vote.second;
        h.object_in_scene.matrix() = transform.cast<double>();
        h.object_in_scene.linear() =
            Eigen::Quaterniond(h.object_in_scene.linear()).normalized().toRotationMatrix();
        // (Judging raw transforms at a looser distance, ICP's capture range,
        // ranked worse on the benchmark scenes than the inlier distance.)
        h.quick_score = CountInliers(few, model, h.object_in_scene, options.inlier_distance);
        per_vote[vi].push_back(h);
        ++kept;
      }
    }
    std::vector<Hypothesis> hypotheses;  // in vote order, whatever the threads did
    for (const auto& list : per_vote) hypotheses.insert(hypotheses.end(), list.begin(), list.end());
    if (options.log && !truth.empty()) {
      for (const Hypothesis& h : hypotheses) {
        const std::string e = TruthError(h.model, h.object_in_scene);
        if (!e.empty())
          std::fprintf(stderr, "  grouping %s: score %.0f %s\n", models[h.model].id.c_str(),
                       h.quick_score, e.c_str());
      }
    }
    std::stable_sort(
        hypotheses.begin(), hypotheses.end(),
        [](const Hypothesis& a, const Hypothesis& b) { return a.quick_score > b.quick_score; });
    {
      // The best transform of each of the most-voted models goes on whatever
      // its raw score (a right model's raw pose can be 10-30° off and score
      // low before ICP), then the best-scoring others.
      std::vector<Hypothesis> coarse;
      std::vector<bool> taken(hypotheses.size(), false);
      for (int vi = 0; vi < std::min<int>(options.voted_models_kept, votes.size()); ++vi) {
        for (std::size_t h = 0; h < hypotheses.size(); ++h) {
          if (hypotheses[h].model != votes[vi].second) continue;
          coarse.push_back(hypotheses[h]);
          taken[h] = true;
          break;
        }
      }
      for (std::size_t h = 0; h < hypotheses.size(); ++h) {
        if (static_cast<int>(coarse.size()) >= options.coarse_hypotheses) break;
        if (!taken[h]) coarse.push_back(hypotheses[h]);
      }
      hypotheses = std::move(coarse);
    }
    timings.matching += Seconds(start);

    // A quick ICP of each on a few points, then the b best: full ICP and verification.
    start = Clock::now();
#pragma omp parallel for num_threads(std::max(1, options.threads)) schedule(dynamic)
    for (int h = 0; h < static_cast<int>(hypotheses.size()); ++h) {
      const Model& model = models[hypotheses[h].model];
      hypotheses[h].object_in_scene = Refine(few, model, hypotheses[h].object_in_scene, few.size(),
                                             options.quick_icp_iterations);
      hypotheses[h].quick_score =
          CountInliers(few, model, hypotheses[h].object_in_scene, options.inlier_distance);
    }
    std::stable_sort(
        hypotheses.begin(), hypotheses.end(),
        [](const Hypothesis& a, const Hypothesis& b) { return a.quick_score > b.quick_score; });
    // One per model and pose: drop near-duplicates before the expensive stage.
    std::vector<Hypothesis> best;
    for (const Hypothesis& h : hypotheses) {
      bool duplicate = false;
      for (const Hypothesis& kept : best) {
        duplicate = duplicate ||
                    (kept.model == h.model &&
                     (kept.object_in_scene.translation() - h.object_in_scene.translation()).norm() <
                         0.005 &&
                     Eigen::AngleAxisd(kept.object_in_scene.linear().transpose() *
                                       h.object_in_scene.linear())
                             .angle() < 0.05);
      }
      if (!duplicate) best.push_back(h);
      if (static_cast<int>(best.size()) >= options.hypotheses) break;
    }
    if (options.log) {
      std::fprintf(stderr, "segment: %zu points, %zu keypoints; votes:", segment.points.size(),
                   query_keypoint.size());
      for (const auto& vote : votes)
        std::fprintf(stderr, " %s:%.1f", models[vote.second].id.c_str(), vote.first);
      std::fprintf(stderr, "\n  hypotheses after quick icp:");
      for (const auto& h : hypotheses)
        std::fprintf(stderr, " %s:%.0f%s", models[h.model].id.c_str(), h.quick_score,
                     TruthError(h.model, h.object_in_scene).c_str());
      std::fprintf(stderr, " (of %zu points)\n", few.size());
    }
    std::vector<Verified> verified(best.size());
#pragma omp parallel for num_threads(std::max(1, options.threads)) schedule(dynamic)
    for (int h = 0; h < static_cast<int>(best.size()); ++h) {
      const Model& model = models[best[h].model];
      const Eigen::Isometry3d refined =
          Refine(points, model, best[h].object_in_scene, 400, options.icp_iterations);
      verified[h] = Evaluate(points, best[h].model, refined);
    }
    for (const Verified& v : verified) {
      if (options.log) {
        std::fprintf(stderr,
                     "  icp %s: fitness %.3f rmse %.2f mm inlier ratio %.3f free-space violation "
                     "%.3f inliers %d%s %s\n",
                     models[v.model].id.c_str(), v.detection.fitness,
                     1000 * v.detection.inlier_rmse, v.detection.inlier_ratio,
                     v.detection.free_space_violation, v.inliers, Accept(v) ? " accepted" : "",
                     TruthError(v.model, v.detection.pose).c_str());
      }
      if (Accept(v)) segment.candidates.push_back(v);
    }
    std::stable_sort(segment.candidates.begin(), segment.candidates.end(),
                     [](const Verified& a, const Verified& b) { return a.inliers > b.inliers; });
    timings.refinement += Seconds(start);
  }

  DetectionResult Detect(const PointCloud& scene) {
    const auto start = Clock::now();
    Prepare();
    DetectionResult result;
    auto stage = Clock::now();
    // Work in the sensor frame's coordinates as given; the sensor origin is the viewpoint.
    SceneSegments segmented = SegmentScene(scene, options.segmentation, options.seed);
    objects = std::move(segmented.objects);
    FitProjection(scene);
    result.timings.segmentation = Seconds(stage);
    result.segments = static_cast<int>(segmented.clusters.size());
    result.table.found = segmented.table.found;
    result.table.plane = segmented.table.plane;
    const Eigen::Vector3d viewpoint = scene.sensor_pose.translation().cast<double>();
    if (objects.empty() || models.empty()) {
      std::vector<Segment> segments(segmented.clusters.size());
      for (std::size_t c = 0; c < segments.size(); ++c) segments[c].points = segmented.clusters[c];
      ReportUnknowns(segments, {}, viewpoint, result);
      result.timings.total = Seconds(start);
      return result;
    }

    stage = Clock::now();
    objects_xyz = ToXyz(objects.points);
    objects_tree.setInputCloud(objects_xyz);
    objects_normals = EstimateNormals(objects_xyz, options.normal_radius, options.threads,
                                      scene.sensor_pose.translation().cast<float>(), nullptr);
    scene_keypoints = ComputeKeypoints(objects_xyz, objects_tree, options);
    scene_descriptors =
        ComputeDescriptors(objects_xyz, objects_normals, scene_keypoints, options, &scene_valid);
    if (scene_descriptors.rows() > 0 && scene_descriptors.dim != dim)
      scene_valid.assign(scene_keypoints.size(), false);
    result.timings.features = Seconds(stage);

    // Segments and their keypoints.
    std::vector<int> cluster_of(objects.size(), -1);
    std::vector<Segment> segments(segmented.clusters.size());
    for (std::size_t c = 0; c < segmented.clusters.size(); ++c) {
      segments[c].points = segmented.clusters[c];
      for (int i : segmented.clusters[c]) cluster_of[i] = static_cast<int>(c);
    }
    for (std::size_t kp = 0; kp < scene_keypoints.size(); ++kp) {
      const int c = cluster_of[scene_keypoints[kp]];
      if (c >= 0) segments[c].keypoints.push_back(static_cast<int>(kp));
    }
    std::vector<int> keypoint_at(objects.size(), -1);
    for (std::size_t kp = 0; kp < scene_keypoints.size(); ++kp)
      keypoint_at[scene_keypoints[kp]] = static_cast<int>(kp);

    std::vector<bool> used(models.size(), false);
    std::vector<int> found;  // the model of each detection
    for (int round = 0; round < static_cast<int>(models.size()) + 16; ++round) {
      for (Segment& segment : segments) {
        if (!segment.evaluated) EvaluateSegment(segment, used, result.timings);
      }
      // The best verified hypothesis over all segments.
      int best_segment = -1;
      for (std::size_t s = 0; s < segments.size(); ++s) {
        if (segments[s].candidates.empty()) continue;
        if (best_segment < 0 ||
            segments[s].candidates[0].inliers > segments[best_segment].candidates[0].inliers) {
          best_segment = static_cast<int>(s);
        }
      }
      if (best_segment < 0) break;
      Verified accepted = segments[best_segment].candidates[0];
      accepted.detection.segment = best_segment;
      used[accepted.model] = true;
      result.detections.push_back(accepted.detection);
      found.push_back(accepted.model);

      // Remove the points the stone explains; what is left of the segment is
      // split again and searched for further stones.
      auto refine_start = Clock::now();
      const float remove2 = static_cast<float>(std::pow(2.0 * options.inlier_distance, 2));
      const std::vector<int>& points = segments[best_segment].points;
      const std::vector<float> d2 =
          SquaredDistancesToModel(models[accepted.model], accepted.detection.pose, points);
      PointCloud rest;
      std::vector<int> rest_index;
      for (std::size_t k = 0; k < points.size(); ++k) {
        if (d2[k] <= remove2) continue;
        rest.points.push_back(objects.points[points[k]]);
        rest_index.push_back(points[k]);
      }
      rest.MarkUnorganized();
      segments[best_segment].points.clear();
      segments[best_segment].keypoints.clear();
      segments[best_segment].candidates.clear();
      for (const auto& cluster : EuclideanClusters(rest, options.segmentation.cluster_tolerance,
                                                   options.segmentation.min_cluster_points)) {
        Segment part;
        for (int i : cluster) {
          part.points.push_back(rest_index[i]);
          if (keypoint_at[rest_index[i]] >= 0) part.keypoints.push_back(keypoint_at[rest_index[i]]);
        }
        segments.push_back(std::move(part));
      }
      // Other segments drop hypotheses of the stone just found; one left
      // without any is searched again among the remaining stones.
      for (Segment& segment : segments) {
        if (!segment.evaluated || segment.candidates.empty()) continue;
        const std::size_t before = segment.candidates.size();
        segment.candidates.erase(
            std::remove_if(segment.candidates.begin(), segment.candidates.end(),
                           [&](const Verified& v) { return used[v.model]; }),
            segment.candidates.end());
        if (segment.candidates.empty() && before > 0) segment.evaluated = false;
      }
      result.timings.refinement += Seconds(refine_start);
    }
    ReportUnknowns(segments, found, viewpoint, result);
    result.timings.total = Seconds(start);
    return result;
  }

  /// Squared distance (m²) from each of `points` (indices into `objects`) to
  /// the nearest point of `model` placed at `pose` (T_CO); +inf where the
  /// model has none near.
  std::vector<float> SquaredDistancesToModel(const Model& model, const Eigen::Isometry3d& pose,
                                             const std::vector<int>& points) const {
    const Eigen::Isometry3d scene_to_model = pose.inverse();
    std::vector<float> queries;
    queries.reserve(3 * points.size());
    for (int index : points) {
      const Eigen::Vector3f q =
          (scene_to_model * objects.points[index].cast<double>()).cast<float>();
      queries.insert(queries.end(), {q.x(), q.y(), q.z()});
    }
    std::vector<int> nn;
    std::vector<float> d2;
    NearestDense(model, queries, nn, d2);
    for (std::size_t k = 0; k < nn.size(); ++k)
      if (nn[k] < 0) d2[k] = std::numeric_limits<float>::infinity();
    return d2;
  }

  /// The segments left unexplained (not emptied by a detection) that are
  /// objects of their own, with their shapes estimated; `found` holds the
  /// model of each of result.detections.
  void ReportUnknowns(const std::vector<Segment>& segments, const std::vector<int>& found,
                      const Eigen::Vector3d& viewpoint, DetectionResult& result) const {
    if (!options.report_unknown || !result.table.found) return;
    const auto started = Clock::now();
    const float explained2 = static_cast<float>(std::pow(options.unknown_explained_distance, 2));
    for (std::size_t s = 0; s < segments.size(); ++s) {
      const std::vector<int>& points = segments[s].points;
      if (static_cast<int>(points.size()) < options.unknown_shape.min_points) continue;
      // A fragment of a stone just found (its rim beyond the removal band).
      std::vector<bool> explained(points.size(), false);
      for (std::size_t k = 0; k < found.size(); ++k) {
        const std::vector<float> d2 =
            SquaredDistancesToModel(models[found[k]], result.detections[k].pose, points);
        for (std::size_t i = 0; i < points.size(); ++i)
          explained[i] = explained[i] || d2[i] <= explained2;
      }
      if (2 * std::count(explained.begin(), explained.end(), true) >
          static_cast<std::ptrdiff_t>(points.size()))
        continue;
      UnknownObject unknown;
      unknown.segment = static_cast<int>(s);
      unknown.points.reserve(points.size());
      for (int index : points) unknown.points.push_back(objects.points[index]);
      unknown.shape =
          EstimateShape(unknown.points, result.table.plane, viewpoint, options.unknown_shape);
      result.unknowns.push_back(std::move(unknown));
    }
    std::stable_sort(result.unknowns.begin(), result.unknowns.end(),
                     [](const UnknownObject& a, const UnknownObject& b) {
                       return a.points.size() > b.points.size();
                     });
    result.timings.unknowns = Seconds(started);
  }
};

Detector::Detector(const DetectorOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
}
Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

void Detector::AddModel(const std::string& id, const PointCloud& surface_points) {
  const PointCloud finite = RemoveNonFinite(surface_points);
  if (finite.empty())
    throw std::invalid_argument("Detector::AddModel: model '" + id + "' has no points");
  Model model;
  model.id = id;
  model.surface = finite;
  model.input_key = PointsKey(finite);
  impl_->Add(std::move(model));
}

void Detector::AddModel(const std::string& id, const geometry::TriangleMesh& mesh) {
  if (mesh.faces.empty())
    throw std::invalid_argument("Detector::AddModel: model '" + id + "' has an empty mesh");
  Model model;
  model.id = id;
  model.mesh = mesh;
  model.input_key = MeshKey(mesh);
  impl_->Add(std::move(model));
}

void Detector::SetDiagnosticTruth(std::vector<std::pair<std::string, Eigen::Isometry3d>> truth) {
  impl_->truth = std::move(truth);
}

PreparationReport Detector::Prepare(const PrepareOptions& options) {
  return impl_->Prepare(options);
}
std::string Detector::PreparationKey() const {
  return HexKey(impl_->PreparationKey());
}
std::size_t Detector::model_count() const {
  return impl_->models.size();
}
const DetectorOptions& Detector::options() const {
  return impl_->options;
}
DetectionResult Detector::Detect(const PointCloud& scene) {
  return impl_->Detect(scene);
}

}  // namespace cairn::perception
