// safetrack-bag-excerpt: copies a short window of a ROS 1 bag into a small bag, byte for byte
// (the tests' real data: tests/data/leg_tracker/). Not installed.
//
//   safetrack-bag-excerpt --bag IN --out OUT --from-s A --to-s B [--topic T ...]
//
// Copies every message of the topics recorded between A and B seconds after the first message
// of the first topic, and from /tf and /tf_static the first message naming each child frame.
#include <CLI/CLI.hpp>

#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <cstdio>
#include <set>
#include <vector>

#include "safetrack/replay/ros_messages.hpp"

int main(int argc, char** argv) {
  CLI::App app{"safetrack-bag-excerpt: a short window of a ROS 1 bag"};
  std::string in_file;
  std::string out_file;
  double from_s = 0.0;
  double to_s = 1.0;
  std::vector<std::string> topics{"/scan", "/odom", "/ground_truth_people_tracks"};
  app.add_option("--bag", in_file)->required()->check(CLI::ExistingFile);
  app.add_option("--out", out_file)->required();
  app.add_option("--from-s", from_s);
  app.add_option("--to-s", to_s);
  app.add_option("--topic", topics);
  CLI11_PARSE(app, argc, argv);
  try {
    rosbag::Bag in(in_file, rosbag::bagmode::Read);
    rosbag::Bag out(out_file, rosbag::bagmode::Write);
    rosbag::View first(in, rosbag::TopicQuery(topics.front()));
    if (first.size() == 0) {
      std::fprintf(stderr, "safetrack-bag-excerpt: no message on %s\n", topics.front().c_str());
      return 2;
    }
    const ros::Time t0 = first.begin()->getTime();
    const ros::Time from = t0 + ros::Duration(from_s);
    const ros::Time to = t0 + ros::Duration(to_s);
    std::size_t copied = 0;
    rosbag::View window(in, rosbag::TopicQuery(topics), from, to);
    for (const rosbag::MessageInstance& m : window) {
      out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
      ++copied;
    }
    // The first /tf message carrying each child frame not seen yet.
    std::set<std::string> children;
    std::vector<std::uint8_t> bytes;
    rosbag::View tf(in, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static"}));
    for (const rosbag::MessageInstance& m : tf) {
      bytes.resize(m.size());
      ros::serialization::OStream s(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
      m.write(s);
      const auto decoded = safetrack::replay::decode_tf_message(bytes);
      if (!decoded) continue;
      bool fresh = false;
      for (const auto& t : *decoded) fresh = children.insert(t.child_frame_id).second || fresh;
      if (!fresh) continue;
      out.write(m.getTopic(), m.getTime(), m, m.getConnectionHeader());
      ++copied;
    }
    out.close();
    std::fprintf(stderr, "safetrack-bag-excerpt: %zu messages written to %s\n", copied,
                 out_file.c_str());
  } catch (const rosbag::BagException& e) {
    std::fprintf(stderr, "safetrack-bag-excerpt: %s\n", e.what());
    return 2;
  }
  return 0;
}
