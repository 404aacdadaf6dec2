#include "safetrack/replay/bag_reader.hpp"

#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cmath>
#include <set>

namespace safetrack::replay {
namespace {

std::int64_t to_ns(const ros::Time& t) {
  return static_cast<std::int64_t>(t.sec) * 1'000'000'000 + static_cast<std::int64_t>(t.nsec);
}

}  // namespace

Expected<BagContents, std::string> read_bag(const std::filesystem::path& file,
                                            const BagTopics& topics) {
  BagContents out;
  try {
    rosbag::Bag bag;
    bag.open(file.string(), rosbag::bagmode::Read);
    rosbag::View all(bag);
    std::map<std::string, std::string> types;  // topic -> datatype
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      types[c->topic] = c->datatype;
    }
    const auto require = [&](const std::string& topic, std::string_view type,
                             std::string_view md5) -> std::optional<std::string> {
      const auto it = types.find(topic);
      if (it == types.end()) {
        std::string names;
        for (const auto& [name, t] : types) names += "\n  " + name + " (" + t + ")";
        return "topic " + topic + " is not in " + file.string() + "; it has:" + names;
      }
      if (it->second != type) {
        return "topic " + topic + " is " + it->second + ", expected " + std::string(type);
      }
      for (const rosbag::ConnectionInfo* c : all.getConnections()) {
        if (c->topic == topic && !md5.empty() && c->md5sum != md5) {
          return "topic " + topic + ": message definition md5 " + c->md5sum + " differs from " +
                 std::string(type) + "'s " + std::string(md5);
        }
      }
      return std::nullopt;
    };
    std::vector<std::string> wanted;
    if (auto e = require(topics.scan, kLaserScanType, kLaserScanMd5)) return Unexpected{*e};
    wanted.push_back(topics.scan);
    if (!topics.odometry.empty()) {
      if (auto e = require(topics.odometry, kOdometryType, kOdometryMd5)) return Unexpected{*e};
      wanted.push_back(topics.odometry);
    }
    if (!topics.ground_truth.empty()) {
      if (auto e = require(topics.ground_truth, kPersonType, {})) return Unexpected{*e};
      wanted.push_back(topics.ground_truth);
    }
    if (topics.read_tf) {
      for (const char* tf : {"/tf", "/tf_static"}) {
        const auto it = types.find(tf);
        if (it != types.end() && (it->second == kTfMessageType || it->second == kTfOldType)) {
          wanted.emplace_back(tf);
        }
      }
    }
    for (const std::string& t : wanted) out.counts[t] = {};

    rosbag::View view(bag, rosbag::TopicQuery(wanted));
    std::vector<std::uint8_t> bytes;
    for (const rosbag::MessageInstance& m : view) {
      const std::string& topic = m.getTopic();
      TopicCount& count = out.counts[topic];
      ++count.messages;
      bytes.resize(m.size());
      ros::serialization::OStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
      m.write(stream);
      const std::int64_t record_ns = to_ns(m.getTime());
      const std::span<const std::uint8_t> b(bytes);
      bool ok = false;
      if (topic == topics.scan) {
        if (auto s = decode_laser_scan(b)) {
          out.scans.push_back({record_ns, std::move(*s)});
          ok = true;
        }
      } else if (topic == topics.odometry) {
        if (auto o = decode_odometry(b)) {
          out.odometry.push_back({record_ns, std::move(*o)});
          ok = true;
        }
      } else if (topic == topics.ground_truth) {
        if (auto p = decode_person(b)) {
          out.labels.push_back({record_ns, *p});
          ok = true;
        }
      } else if (topic == "/tf" || topic == "/tf_static") {
        if (auto tf = decode_tf_message(b)) {
          for (TransformMsg& t : *tf) {
            out.transforms.push_back({record_ns, topic == "/tf_static", std::move(t)});
          }
          ok = true;
        }
      }
      if (!ok) ++count.malformed;
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    return Unexpected{file.string() + ": " + e.what()};
  } catch (const ros::Exception& e) {
    return Unexpected{file.string() + ": " + e.what()};
  }
  return out;
}

Expected<PlanarMount, std::string> lookup_mount(const std::vector<BagTransform>& transforms,
                                                const std::string& parent,
                                                const std::string& child) {
  const auto strip = [](std::string s) {
    if (!s.empty() && s.front() == '/') s.erase(0, 1);
    return s;
  };
  // The first transform of each child frame: its parent and pose.
  std::map<std::string, const TransformMsg*> edge;
  for (const BagTransform& t : transforms) {
    edge.emplace(strip(t.msg.child_frame_id), &t.msg);
  }
  const std::string target = strip(parent);
  std::string frame = strip(child);
  // Compose parent_T_child = ... * T(frame's parent, frame): planar, with the height summed.
  PlanarMount m;
  std::set<std::string> visited;
  while (frame != target) {
    if (!visited.insert(frame).second) {
      return Unexpected{"the transforms from " + child + " form a loop"};
    }
    const auto it = edge.find(frame);
    if (it == edge.end()) {
      return Unexpected{"no transform chain from " + child + " to " + parent +
                        " in the bag's /tf and /tf_static (it ends at " + frame + ")"};
    }
    const TransformMsg& t = *it->second;
    const auto& q = t.rotation;
    const double yaw = yaw_of_quaternion(q[0], q[1], q[2], q[3]);
    // p_parent = R(yaw) * p_frame + translation.
    const double c = std::cos(yaw);
    const double s = std::sin(yaw);
    m = {t.translation[0] + c * m.x_m - s * m.y_m, t.translation[1] + s * m.x_m + c * m.y_m,
         t.translation[2] + m.z_m, yaw + m.yaw_rad};
    frame = strip(t.header.frame_id);
  }
  m.yaw_rad = std::atan2(std::sin(m.yaw_rad), std::cos(m.yaw_rad));
  return m;
}

}  // namespace safetrack::replay
