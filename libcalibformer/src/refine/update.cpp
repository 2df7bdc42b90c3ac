#include "calibformer/refine/update.h"

namespace calibformer::refine {

geometry::Pose apply_update(const Vector6d& xi, const geometry::Pose& T_start) {
  const geometry::Pose delta =
      geometry::pose_from_rt(geometry::rotation_from_axis_angle(xi.tail<3>()), xi.head<3>());
  return delta * T_start;
}

Vector6d update_between(const geometry::Pose& T, const geometry::Pose& T_start) {
  const geometry::Pose delta = T * T_start.inverse();
  Vector6d xi;
  xi.head<3>() = delta.translation();
  xi.tail<3>() = geometry::axis_angle_from_rotation(delta.linear());
  return xi;
}

}  // namespace calibformer::refine
