// Pose files of `cascade inspect`: {"R": [9 values, row-major], "t": [3 values, mm]}.
#include "core/errors.h"
#include "io/io.h"
#include "io/io_internal.h"

namespace cascade {

Rigid3d ReadPoseJson(const fs::path& path) {
  const io_internal::Json json = io_internal::ParseJsonFile(path);
  const std::string where = path.string();
  CASCADE_INPUT_CHECK(json.is_object(),
                      where << ": expected an object {\"R\": [9 numbers], \"t\": [3 numbers]}");
  const std::vector<double> r = io_internal::GetNumbers(json, "R", where, 9);
  const std::vector<double> t = io_internal::GetNumbers(json, "t", where, 3);
  Rigid3d pose = Rigid3d::FromRowMajor(r, t);
  const Eigen::Matrix3d& rot = pose.rotation;
  CASCADE_INPUT_CHECK(rot.allFinite() && pose.translation.allFinite(),
                      where << ": keys 'R' and 't' must be finite");
  CASCADE_INPUT_CHECK(
      (rot.transpose() * rot - Eigen::Matrix3d::Identity()).norm() < 0.02 && rot.determinant() > 0,
      where << ": key 'R' must be a rotation matrix (row-major, orthonormal, determinant +1)");
  pose.rotation = NearestRotation(rot);
  return pose;
}

}  // namespace cascade
