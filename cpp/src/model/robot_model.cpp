#include "advplan/model/robot_model.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace advplan {

const char* to_string(JointType type) {
  switch (type) {
    case JointType::Fixed: return "fixed";
    case JointType::Revolute: return "revolute";
    case JointType::Continuous: return "continuous";
    case JointType::Prismatic: return "prismatic";
  }
  return "unknown";
}

std::vector<std::string> RobotModel::joint_names() const {
  std::vector<std::string> names;
  for (int joint : active_joints_) names.push_back(joints_[joint].name);
  return names;
}

std::vector<std::string> RobotModel::link_names() const {
  std::vector<std::string> names;
  for (const auto& link : links_) names.push_back(link.name);
  return names;
}

int RobotModel::link_index(const std::string& name) const {
  for (int i = 0; i < num_links(); ++i) {
    if (links_[i].name == name) return i;
  }
  std::string known;
  for (const auto& link : links_) known += (known.empty() ? "" : ", ") + link.name;
  throw std::invalid_argument("unknown link '" + name + "' in robot '" + name_ + "' (links: " + known + ")");
}

FkWorkspace RobotModel::make_workspace() const {
  FkWorkspace ws;
  ws.T_model_link.assign(links_.size(), Eigen::Isometry3d::Identity());
  return ws;
}

void RobotModel::check_configuration(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  if (q.size() != dof()) {
    throw std::invalid_argument("configuration has " + std::to_string(q.size()) + " entries, expected " +
                                std::to_string(dof()) + " (the joints of '" + name_ + "')");
  }
  for (int i = 0; i < dof(); ++i) {
    if (!std::isfinite(q[i])) {
      std::ostringstream message;
      message << "configuration entry " << i << " (joint '" << joints_[active_joints_[i]].name << "') is " << q[i];
      throw std::invalid_argument(message.str());
    }
  }
}

bool RobotModel::within_limits(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  return q.size() == dof() && (q.array() >= lower_.array()).all() && (q.array() <= upper_.array()).all();
}

void RobotModel::forward_kinematics(const Eigen::Ref<const Eigen::VectorXd>& q, FkWorkspace& ws) const {
  check_configuration(q);
  if (ws.T_model_link.size() != links_.size()) {
    throw std::invalid_argument("FK workspace was made for another robot (" + std::to_string(ws.T_model_link.size()) +
                                " links, this one has " + std::to_string(links_.size()) + ")");
  }
  forward_kinematics_unchecked(q, ws);
}

void RobotModel::forward_kinematics_unchecked(const Eigen::Ref<const Eigen::VectorXd>& q, FkWorkspace& ws) const {
  ws.T_model_link[0].setIdentity();
  for (std::size_t i = 1; i < links_.size(); ++i) {
    const Joint& joint = joints_[links_[i].parent_joint];
    const double position = joint.active_index >= 0 ? q[joint.active_index] : joint.held_position;
    Eigen::Isometry3d& T = ws.T_model_link[i];
    const Eigen::Isometry3d& parent = ws.T_model_link[joint.parent_link];
    if (joint.origin_rotates) {
      T = parent * joint.T_parent_joint;
    } else {  // the product's own numbers, without its multiplications by 0 and 1
      T.linear() = parent.linear();
      T.translation() = parent.linear() * joint.T_parent_joint.translation() + parent.translation();
    }
    switch (joint.type) {
      case JointType::Fixed: break;
      case JointType::Revolute:
      case JointType::Continuous:
        if (joint.axis_index < 0) {
          T.rotate(Eigen::AngleAxisd(position, joint.axis));
        } else {
          // Rotation about a coordinate axis: rotate the two other columns in place.
          const double c = std::cos(position), s = joint.axis_sign * std::sin(position);
          const int a = (joint.axis_index + 1) % 3, b = (joint.axis_index + 2) % 3;
          const Eigen::Vector3d col_a = T.linear().col(a), col_b = T.linear().col(b);
          T.linear().col(a) = c * col_a + s * col_b;
          T.linear().col(b) = c * col_b - s * col_a;
        }
        break;
      case JointType::Prismatic: T.translate(position * joint.axis); break;
    }
  }
}

Eigen::Isometry3d RobotModel::link_pose(const Eigen::Ref<const Eigen::VectorXd>& q, int link) const {
  if (link < 0 || link >= num_links()) throw std::invalid_argument("link index " + std::to_string(link) + " out of range");
  FkWorkspace ws = make_workspace();
  forward_kinematics(q, ws);
  return ws.T_model_link[link];
}

void RobotModel::link_origins_unchecked(const double* q, const std::vector<int>& links, double* out) const {
  // Per thread, because this runs once per tree node and must not allocate; bounded: one transform
  // per link (a few kilobytes), re-made for a robot of another size. (Scratch that grows with the
  // plan lives in the plan's CostWorkspace instead.)
  thread_local FkWorkspace ws;
  if (ws.T_model_link.size() != links_.size()) ws = make_workspace();
  forward_kinematics_unchecked(Eigen::Map<const Eigen::VectorXd>(q, dof()), ws);
  for (std::size_t k = 0; k < links.size(); ++k) Eigen::Map<Eigen::Vector3d>(out + 3 * k) = ws.T_model_link[links[k]].translation();
}

Eigen::Matrix<double, 6, Eigen::Dynamic> RobotModel::jacobian(const Eigen::Ref<const Eigen::VectorXd>& q, int link,
                                                              const Eigen::Vector3d& point_in_link) const {
  if (link < 0 || link >= num_links()) throw std::invalid_argument("link index " + std::to_string(link) + " out of range");
  if (!point_in_link.allFinite()) throw std::invalid_argument("jacobian: point contains NaN or infinity");
  FkWorkspace ws = make_workspace();
  forward_kinematics(q, ws);
  const Eigen::Vector3d point = ws.T_model_link[link] * point_in_link;
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, dof());
  for (int l = link; links_[l].parent_joint >= 0;) {
    const Joint& joint = joints_[links_[l].parent_joint];
    if (joint.active_index >= 0) {
      // The joint frame equals the child link frame at zero motion; the axis is the same in both.
      const Eigen::Isometry3d& T_joint = ws.T_model_link[joint.child_link];
      const Eigen::Vector3d axis = T_joint.linear() * joint.axis;
      if (joint.type == JointType::Prismatic) {
        J.block<3, 1>(0, joint.active_index) = axis;
      } else {
        J.block<3, 1>(0, joint.active_index) = axis.cross(point - T_joint.translation());
        J.block<3, 1>(3, joint.active_index) = axis;
      }
    }
    l = joint.parent_link;
  }
  return J;
}

}  // namespace advplan
