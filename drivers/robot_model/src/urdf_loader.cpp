#include "safetrack/robot_model/urdf_loader.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <console_bridge/console.h>
#include <expat.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <climits>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>

namespace safetrack::robot {
namespace {

using U = Unexpected<std::string>;

/// Collects urdfdom's messages (warnings and errors) while installed.
class CapturingHandler final : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/,
           int /*line*/) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_WARN) return;
    if (!messages_.empty()) messages_ += "; ";
    messages_ += text;
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      if (!errors_.empty()) errors_ += "; ";
      errors_ += text;
    }
  }
  const std::string& messages() const { return messages_; }
  /// The error-level messages only: urdfdom reports an element it could not parse (a collision
  /// with radius="nan") as an error, drops the element and still returns the model.
  const std::string& errors() const { return errors_; }

 private:
  std::string messages_;
  std::string errors_;
};

/// Deeper element nesting than any URDF needs (robot/link/collision/geometry/mesh is 5).
constexpr int kMaxXmlDepth = 64;

/// Checks the XML's element nesting with expat, which parses without recursion: urdfdom's
/// TinyXML recurses once per level, and a 50,000-deep document overflows the stack. Also names
/// the line of malformed XML, which TinyXML does not.
Status<std::string> check_xml_depth(std::string_view xml) {
  struct State {
    XML_Parser parser{nullptr};
    int depth{0};
    std::string error;
  };
  const std::unique_ptr<XML_ParserStruct, decltype(&XML_ParserFree)> parser(
      XML_ParserCreate(nullptr), &XML_ParserFree);
  if (!parser) return U{"cannot create the XML depth check"};
  State state{parser.get(), 0, {}};
  XML_SetUserData(parser.get(), &state);
  XML_SetElementHandler(
      parser.get(),
      [](void* user, const XML_Char* name, const XML_Char** /*attributes*/) {
        auto& st = *static_cast<State*>(user);
        if (++st.depth > kMaxXmlDepth) {
          st.error = "element <" + std::string(name) + "> at line " +
                     std::to_string(XML_GetCurrentLineNumber(st.parser)) + " is nested " +
                     std::to_string(st.depth) + " deep, more than the " +
                     std::to_string(kMaxXmlDepth) + " allowed";
          XML_StopParser(st.parser, XML_FALSE);
        }
      },
      [](void* user, const XML_Char* /*name*/) { --static_cast<State*>(user)->depth; });
  const auto length = static_cast<int>(std::min<std::size_t>(xml.size(), INT32_MAX));
  if (XML_Parse(parser.get(), xml.data(), length, XML_TRUE) == XML_STATUS_ERROR) {
    if (!state.error.empty()) return U{state.error};
    return U{std::string(XML_ErrorString(XML_GetErrorCode(parser.get()))) + " at line " +
             std::to_string(XML_GetCurrentLineNumber(parser.get()))};
  }
  return {};
}

/// A mesh scale of 0 would shrink the link to nothing (RobotModel checks the other shapes).
bool positive_finite_scale(const urdf::Vector3& v) {
  const auto ok = [](double x) { return std::isfinite(x) && x > 0.0; };
  return ok(v.x) && ok(v.y) && ok(v.z);
}

std::mutex& parse_mutex() {
  static std::mutex m;
  return m;
}

Eigen::Isometry3d to_isometry(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(p.position.x, p.position.y, p.position.z));
  t.rotate(Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized());
  return t;
}

Expected<std::string, std::string> resolve_mesh_path(const std::string& name,
                                                     const std::string& base_dir,
                                                     const UrdfLoadOptions& options) {
  constexpr std::string_view kFile = "file://";
  constexpr std::string_view kPackage = "package://";
  if (name.rfind(kFile, 0) == 0) return name.substr(kFile.size());
  if (name.rfind(kPackage, 0) == 0) {
    const std::string rest = name.substr(kPackage.size());
    const auto slash = rest.find('/');
    const std::string pkg = rest.substr(0, slash);
    const auto it = options.package_dirs.find(pkg);
    if (it == options.package_dirs.end()) {
      return U{"mesh '" + name + "': package '" + pkg + "' is not in package_dirs"};
    }
    return (std::filesystem::path(it->second) /
            (slash == std::string::npos ? "" : rest.substr(slash + 1)))
        .string();
  }
  const std::filesystem::path p(name);
  if (p.is_absolute()) return name;
  return (std::filesystem::path(base_dir) / p).string();
}

Expected<RobotModel, std::string> convert(const urdf::ModelInterface& urdf_model,
                                          const std::string& base_dir,
                                          const UrdfLoadOptions& options) {
  std::vector<Link> links;
  // urdfdom keeps links and joints in maps (sorted by name): deterministic order.
  for (const auto& [name, ulink] : urdf_model.links_) {
    Link link;
    link.name = name;
    auto collisions = ulink->collision_array;
    if (collisions.empty() && ulink->collision) collisions.push_back(ulink->collision);
    for (std::size_t k = 0; k < collisions.size(); ++k) {
      const auto& col = collisions[k];
      const std::string where = "link '" + name + "': <collision> " + std::to_string(k + 1);
      // A collision without geometry would silently take the link out of the envelope.
      if (!col || !col->geometry) return U{where + ": no usable <geometry>"};
      CollisionShape shape;
      shape.origin = to_isometry(col->origin);
      const urdf::Geometry& g = *col->geometry;
      switch (g.type) {
        case urdf::Geometry::BOX: {
          const auto& b = static_cast<const urdf::Box&>(g);
          shape.geometry = BoxShape{Eigen::Vector3d(b.dim.x, b.dim.y, b.dim.z)};
          break;
        }
        case urdf::Geometry::CYLINDER: {
          const auto& c = static_cast<const urdf::Cylinder&>(g);
          shape.geometry = CylinderShape{c.radius, c.length};
          break;
        }
        case urdf::Geometry::SPHERE:
          shape.geometry = SphereShape{static_cast<const urdf::Sphere&>(g).radius};
          break;
        case urdf::Geometry::MESH: {
          const auto& m = static_cast<const urdf::Mesh&>(g);
          if (!positive_finite_scale(m.scale)) {
            return U{where + ": <mesh scale> must be three positive finite numbers"};
          }
          auto path = resolve_mesh_path(m.filename, base_dir, options);
          if (!path) return U{"link '" + name + "': " + path.error()};
          auto mesh = load_mesh(*path, Eigen::Vector3d(m.scale.x, m.scale.y, m.scale.z));
          if (!mesh) return U{"link '" + name + "': " + mesh.error()};
          shape.geometry = std::move(*mesh);
          break;
        }
        default:
          return U{"link '" + name + "': unsupported collision geometry"};
      }
      link.collisions.push_back(std::move(shape));
    }
    links.push_back(std::move(link));
  }
  std::vector<Joint> joints;
  for (const auto& [name, ujoint] : urdf_model.joints_) {
    Joint joint;
    joint.name = name;
    switch (ujoint->type) {
      case urdf::Joint::FIXED:
        joint.type = JointType::kFixed;
        break;
      case urdf::Joint::REVOLUTE:
        joint.type = JointType::kRevolute;
        break;
      case urdf::Joint::CONTINUOUS:
        joint.type = JointType::kContinuous;
        break;
      case urdf::Joint::PRISMATIC:
        joint.type = JointType::kPrismatic;
        break;
      default:
        return U{"joint '" + name + "': unsupported joint type (floating, planar or unknown)"};
    }
    joint.parent_link = ujoint->parent_link_name;
    joint.child_link = ujoint->child_link_name;
    joint.origin = to_isometry(ujoint->parent_to_joint_origin_transform);
    joint.axis = Eigen::Vector3d(ujoint->axis.x, ujoint->axis.y, ujoint->axis.z);
    if (ujoint->limits) {
      joint.limits = JointLimits{ujoint->limits->lower, ujoint->limits->upper,
                                 ujoint->limits->velocity, ujoint->limits->effort};
    }
    joints.push_back(std::move(joint));
  }
  return RobotModel::create(urdf_model.getName(), std::move(links), std::move(joints));
}

}  // namespace

Expected<MeshShape, std::string> load_mesh(const std::string& path, const Eigen::Vector3d& scale) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return U{"mesh file not found: '" + path + "'"};
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    return U{"cannot load mesh '" + path + "': " + importer.GetErrorString()};
  }
  MeshShape mesh;
  mesh.source = path;
  const Eigen::Vector3f s = scale.cast<float>();
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh* m = scene->mMeshes[mi];
    for (unsigned fi = 0; fi < m->mNumFaces; ++fi) {
      const aiFace& f = m->mFaces[fi];
      if (f.mNumIndices != 3) continue;  // points and lines carry no surface
      for (unsigned k = 0; k < 3; ++k) {
        const aiVector3D& v = m->mVertices[f.mIndices[k]];
        mesh.vertices.emplace_back(v.x * s.x(), v.y * s.y(), v.z * s.z());
      }
    }
  }
  if (mesh.vertices.empty()) return U{"mesh '" + path + "' has no triangles"};
  if (!std::all_of(mesh.vertices.begin(), mesh.vertices.end(),
                   [](const Eigen::Vector3f& v) { return v.allFinite(); })) {
    return U{"mesh '" + path + "' has non-finite vertices"};
  }
  mesh.update_bounds();
  return mesh;
}

Expected<RobotModel, std::string> load_urdf_string(std::string_view xml,
                                                   const std::string& base_dir,
                                                   const UrdfLoadOptions& options) {
  if (auto depth = check_xml_depth(xml); !depth) return U{"malformed URDF: " + depth.error()};
  urdf::ModelInterfaceSharedPtr parsed;
  std::string messages;
  std::string errors;
  {
    const std::lock_guard lock(parse_mutex());
    CapturingHandler handler;
    console_bridge::OutputHandler* previous = console_bridge::getOutputHandler();
    console_bridge::useOutputHandler(&handler);
    parsed = urdf::parseURDF(std::string(xml));
    console_bridge::useOutputHandler(previous);
    messages = handler.messages();
    errors = handler.errors();
  }
  if (!parsed) {
    return U{"malformed URDF: " +
             (messages.empty() ? std::string("urdfdom rejected it") : messages)};
  }
  if (!errors.empty()) return U{"malformed URDF: " + errors};
  return convert(*parsed, base_dir, options);
}

Expected<RobotModel, std::string> load_urdf_file(const std::string& path,
                                                 const UrdfLoadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return U{"cannot open URDF file '" + path + "'"};
  std::ostringstream text;
  text << in.rdbuf();
  auto model =
      load_urdf_string(text.str(), std::filesystem::path(path).parent_path().string(), options);
  if (!model) return U{path + ": " + model.error()};
  return model;
}

}  // namespace safetrack::robot
