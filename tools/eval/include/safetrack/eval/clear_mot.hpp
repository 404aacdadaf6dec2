#pragma once
// CLEAR-MOT metrics (K. Bernardin, R. Stiefelhagen, "Evaluating Multiple Object Tracking
// Performance: The CLEAR MOT Metrics", EURASIP J. Image and Video Processing, 2008), frame by
// frame, for tracks against ground truth in the robot frame.
//
// Per frame t (Bernardin & Stiefelhagen, section 2.1.1, as py-motmetrics implements it):
//  1. Keep correspondences: an object o whose last matched hypothesis h is present again and
//     still within the gate keeps h.
//  2. Match the rest one-to-one among the pairs within the gate, minimising the summed centre
//     distance (Hungarian, optimal) or taking pairs in order of distance (greedy).
//  3. A match (o, h) whose h differs from o's last matched hypothesis is an ID switch (a
//     mismatch); unmatched objects are misses (FN); unmatched hypotheses are false positives.
//
//   MOTA = 1 - (FN + FP + IDSW) / GT         (GT: object-frames evaluated)
//   MOTP = sum of centre distances of matches / number of matches   [m]
//   FRAG = times an object's matched run is interrupted and later resumed
//          (counted on the object's evaluated frames: an occlusion alone is no fragmentation)
//   MT / ML = objects matched in >= 80 % / < 20 % of their evaluated frames
//
// Gate: a pair (o, h) is within the gate if its distance is at most match_distance_m. With
// Gate::kCentre the distance is between the track position and the object's truth point (the
// standard); with Gate::kFootprint it is from the track position to the nearest point of the
// object's footprint (zero inside it), so a track on any part of a long object (a wall, a
// forklift) can match it. MOTP is always the centre distance.
//
// Classes: each object is dynamic (it moves at some time: people, vehicles) or static
// (furniture). Rows are reported per class and for all objects. A false positive within the gate
// of some object is a duplicate on it (a second track on a split person, on another leg of a
// table, on a wall fragment): it goes to the row of the nearest such object and is also counted
// as "on objects", so splits and phantoms can be told apart. A phantom (near no object) goes to
// the dynamic row if the track is classified moving, else to the static row.
//
// Don't-care objects: an object given with `evaluated = false` (hidden from every sensor, or
// beyond the evaluation region) takes part in the matching, but a track matched to it is neither
// a match nor a false positive, and the object is no miss (a track coasting through an occlusion
// is not penalised).
//
// Static objects never moving: a static object is reported moving in a frame if its matched track
// or a duplicate on it is classified moving; such frames are counted, and the longest run of
// consecutive (evaluated) frames of one object is reported.
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "safetrack/drivers/sim/sim_world.hpp"

namespace safetrack::eval {

enum class ObjectClass : std::uint8_t { kDynamic = 0, kStatic = 1 };
enum class Matching : std::uint8_t { kHungarian = 0, kGreedy = 1 };
enum class Gate : std::uint8_t { kFootprint = 0, kCentre = 1 };

struct MotParams {
  double match_distance_m{0.5};  ///< largest gate distance of a match [m]
  Matching matching{Matching::kHungarian};
  Gate gate{Gate::kFootprint};
  double mostly_tracked_ratio{0.8};  ///< MT: matched in at least this share of its frames
  double mostly_lost_ratio{0.2};     ///< ML: matched in less than this share of its frames
};

/// One ground-truth object in one frame, in the robot base frame.
struct GtObject {
  std::uint32_t id{0};
  ObjectClass cls{ObjectClass::kDynamic};
  double x_m{0.0};  ///< truth point [m]
  double y_m{0.0};
  bool evaluated{true};               ///< false: don't care (hidden, out of the region)
  std::vector<sim::Shape> footprint;  ///< base frame; empty: the truth point only
};

/// One reported track in one frame, in the robot base frame.
struct Hypothesis {
  std::uint64_t id{0};
  double x_m{0.0};
  double y_m{0.0};
  bool is_moving{false};
};

/// One row of the result table.
struct MotRow {
  std::uint64_t gt{0};       ///< object-frames evaluated
  std::uint64_t matches{0};  ///< true positives
  std::uint64_t misses{0};   ///< false negatives (FN)
  std::uint64_t false_positives{0};
  /// Of the false positives, those within the gate of some object: a second track on an object
  /// already matched (a split person, the legs of a table, wall fragments), not a phantom.
  std::uint64_t false_positives_on_objects{0};
  std::uint64_t id_switches{0};
  std::uint64_t fragmentations{0};
  double distance_sum_m{0.0};  ///< summed centre distance of the matches [m]
  std::uint32_t objects{0};    ///< distinct objects evaluated at least once
  std::uint32_t mostly_tracked{0};
  std::uint32_t mostly_lost{0};

  /// 1 - (FN + FP + IDSW) / GT; 1 when there is no ground truth and no error.
  double mota() const;
  /// Mean centre distance of the matches [m]; 0 without matches.
  double motp_m() const;
};

struct MotSummary {
  std::uint64_t frames{0};
  MotRow dynamic;
  MotRow statics;
  MotRow all;
  std::uint64_t dont_care_matches{0};          ///< tracks matched to don't-care objects
  std::uint64_t dont_care_false_positives{0};  ///< further tracks on don't-care objects
  std::uint64_t static_moving_frames{0};       ///< frames a static object's track was moving
  std::uint32_t static_longest_moving_run{0};  ///< longest such run [frames]
  std::uint32_t static_longest_run_object{0};  ///< the object of that run (0: none)
};

/// Distance from a point to the union of shapes (0 inside); +inf for no shapes.
double distance_to_footprint(std::span<const sim::Shape> shapes, double x_m, double y_m);

/// Optimal one-to-one assignment minimising the summed cost over the allowed pairs, most pairs
/// first: cost[r * cols + c] < 0 marks a forbidden pair. @return per row the column, or -1.
std::vector<int> hungarian_assignment(std::span<const double> cost, int rows, int cols);

class MotAccumulator {
 public:
  explicit MotAccumulator(const MotParams& params);

  /// Adds one frame. Object ids must be unique within the frame, and so must hypothesis ids.
  void add_frame(std::span<const GtObject> gt, std::span<const Hypothesis> hyps);

  MotSummary summary() const;
  const MotParams& params() const { return params_; }

 private:
  struct ObjectState {
    ObjectClass cls{ObjectClass::kDynamic};
    bool has_last{false};
    std::uint64_t last_hypothesis{0};  ///< last matched hypothesis (evaluated frames only)
    bool matched_prev{false};          ///< matched in its previous evaluated frame
    bool ever_matched{false};
    std::uint64_t frames{0};   ///< evaluated frames
    std::uint64_t matched{0};  ///< of which matched
    std::uint32_t moving_run{0};
  };

  MotRow& row(ObjectClass c) {
    return c == ObjectClass::kStatic ? summary_.statics : summary_.dynamic;
  }

  MotParams params_;
  MotSummary summary_;
  std::map<std::uint32_t, ObjectState> objects_;
  std::map<std::uint32_t, std::uint64_t> correspondence_;  ///< object -> last hypothesis (any)
};

}  // namespace safetrack::eval
