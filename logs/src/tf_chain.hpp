#pragma once
/// The mounting a ROS log states for its DVL: the chain of static transforms (/tf_static, ROS 1
/// and ROS 2 alike) from the DVL message's frame_id up to the body's, in the streams' frames
/// (PROTOCOL section 1, "The mounting a log states"). Internal to dvlinit::logs.
#include <optional>
#include <string>
#include <vector>

#include "dvlinit/logs/ros2/messages.hpp"
#include "dvlinit/logs/vehicle_log.hpp"

namespace dvlinit::logs {

/// The chain from dvl_id up to body_id, composed (p_parent = R p_child at each step), as
/// T = P R A^T and lever = P t: P the body's convention to FRD, A the DVL's axes as read
/// (dvl.v = A v_logged). nullopt when no transform has the DVL's frame as its child, the two ids
/// are one, either is empty, or no chain joins them (a cycle included).
std::optional<StatedMounting> mounting_from_tf(const std::vector<ros2::StaticTransform>& tf,
                                               const std::string& body_id,
                                               const std::string& dvl_id, const Mat3& P,
                                               const Mat3& A);

}  // namespace dvlinit::logs
