#include "scene_svg.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "safetrack/core/pose2d.hpp"

namespace safetrack::tools {
namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                    "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"};

class Canvas {
 public:
  explicit Canvas(const SceneSvgOptions& o)
      : o_(o), size_px_(2.0 * o.half_extent_m * o.pixels_per_m) {}
  // Base frame: x forward drawn up, y left drawn left (the usual robotics top view).
  double px(double y_m) const { return (o_.half_extent_m - y_m) * o_.pixels_per_m; }
  double py(double x_m) const { return (o_.half_extent_m - x_m) * o_.pixels_per_m; }
  double len(double m) const { return m * o_.pixels_per_m; }
  double size() const { return size_px_; }
  std::string out;

 private:
  SceneSvgOptions o_;
  double size_px_;
};

}  // namespace

std::string render_scene_svg(const std::vector<TrackSample>& samples, const sim::SimWorld* world,
                             double world_t_s, const SceneSvgOptions& options) {
  Canvas c(options);
  const double legend_h = options.subtitle.empty() ? 70.0 : 90.0;
  const double legend_y = options.subtitle.empty() ? 0.0 : 18.0;
  c.out += fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" "
      "viewBox=\"0 0 {0:.0f} {1:.0f}\" font-family=\"sans-serif\">\n"
      "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      c.size(), c.size() + legend_h);
  // 1 m grid.
  const int h = static_cast<int>(options.half_extent_m);
  for (int k = -h; k <= h; ++k) {
    c.out += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"0\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#eee\"/>"
        "<line x1=\"0\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\" stroke=\"#eee\"/>\n",
        c.px(k), c.py(k), c.size());
  }

  if (world != nullptr) {
    const Pose2D T_base_world = inverse(world->robot_pose(world_t_s));
    std::vector<sim::Shape> shapes;
    world->shapes_at(world_t_s, shapes);
    for (const sim::Shape& s : shapes) {
      const Pose2D p = compose(T_base_world, Pose2D{s.cx_m, s.cy_m, s.yaw_rad});
      if (s.kind == sim::Shape::Kind::kCircle) {
        c.out += fmt::format(
            "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\" fill=\"#ccc\" stroke=\"#888\"/>\n",
            c.px(p.y_m), c.py(p.x_m), c.len(s.radius_m));
      } else {
        // Rotation: base yaw turns x (up) toward y (left), i.e. counter-clockwise on the page.
        const double deg = -p.yaw_rad * 180.0 / std::numbers::pi;
        c.out += fmt::format(
            "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#ddd\" "
            "stroke=\"#888\" transform=\"rotate({:.1f} {:.1f} {:.1f})\"/>\n",
            c.px(p.y_m) - c.len(s.half_y_m), c.py(p.x_m) - c.len(s.half_x_m), c.len(2 * s.half_y_m),
            c.len(2 * s.half_x_m), deg, c.px(p.y_m), c.py(p.x_m));
      }
    }
    for (const sim::TruthObject& o : world->truth_at(world_t_s)) {
      if (o.label != "person") continue;
      const Pose2D p = compose(T_base_world, Pose2D{o.x_m, o.y_m, 0.0});
      c.out += fmt::format(
          "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{:.1f}\" fill=\"none\" stroke=\"black\" "
          "stroke-dasharray=\"4 3\"/>\n",
          c.px(p.y_m), c.py(p.x_m), c.len(0.3));
    }
  }

  // Robot footprint 0.8 x 0.6 m at the origin.
  c.out += fmt::format(
      "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"#333\"/>\n",
      c.px(0.3), c.py(0.4), c.len(0.6), c.len(0.8));

  // Trails per track id; the last sample of each track gets a marker and velocity arrow.
  std::map<std::uint64_t, std::vector<const TrackSample*>> trails;
  for (const TrackSample& s : samples) {
    if (s.confirmed) trails[s.id].push_back(&s);
  }
  const double t_last = samples.empty() ? 0.0 : samples.back().t_s;
  std::size_t colour = 0;
  for (const auto& [id, trail] : trails) {
    const char* col = kPalette[colour++ % std::size(kPalette)];
    std::string points;
    for (const TrackSample* s : trail)
      points += fmt::format("{:.1f},{:.1f} ", c.px(s->y_m), c.py(s->x_m));
    c.out += fmt::format(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\" "
        "stroke-opacity=\"0.7\"/>\n",
        points, col);
    const TrackSample& last = *trail.back();
    if (t_last - last.t_s > 0.25) continue;  // track ended before the picture was taken
    c.out += fmt::format(
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"6\" fill=\"{}\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"13\">#{}{}</text>\n",
        c.px(last.y_m), c.py(last.x_m), col, c.px(last.y_m) + 8, c.py(last.x_m) - 8, id,
        last.moving ? " moving" : "");
    if (last.moving) {
      c.out += fmt::format(
          "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" "
          "stroke-width=\"3\"/>\n",
          c.px(last.y_m), c.py(last.x_m), c.px(last.y_m + last.vy_mps),
          c.py(last.x_m + last.vx_mps), col);
    }
  }

  if (!options.subtitle.empty()) {
    c.out += fmt::format("<text x=\"10\" y=\"{:.0f}\" font-size=\"13\">{}</text>\n", c.size() + 43,
                         options.subtitle);
  }
  c.out += fmt::format(
      "<text x=\"10\" y=\"{:.0f}\" font-size=\"15\">{}</text>\n"
      "<text x=\"10\" y=\"{:.0f}\" font-size=\"12\" fill=\"#555\">Robot frame (black), 1 m grid, x "
      "forward is up. Lines: trails of confirmed tracks; dots: current tracks, arrow: 1 s of "
      "velocity.</text>\n"
      "<text x=\"10\" y=\"{:.0f}\" font-size=\"12\" fill=\"#555\">Dashed circles: simulated people "
      "(ground truth); grey: simulated furniture and walls.</text>\n</svg>\n",
      c.size() + 25, options.title, c.size() + 45 + legend_y, c.size() + 62 + legend_y);
  return c.out;
}

}  // namespace safetrack::tools
