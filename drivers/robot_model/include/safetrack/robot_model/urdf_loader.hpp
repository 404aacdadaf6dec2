#pragma once
// URDF -> RobotModel. urdfdom parses the XML (its console_bridge messages are captured into the
// returned error, not printed); collision meshes are loaded through assimp (STL, and any other
// format assimp reads), scale applied. Visual elements, inertia, mimic and transmissions are
// ignored; floating and planar joints are rejected.
//
// Refused, with the element named: any error urdfdom reports (it drops a <collision> whose
// numbers do not parse, e.g. radius="nan", "abc" or "0,06", and still returns the model, which
// would lose the link's shapes), a <collision> without usable geometry, and XML nested deeper
// than 64 elements (checked with expat first: urdfdom's TinyXML recurses per level and a
// 50,000-deep file overflows the stack).
//
// Mesh file names: "file:///abs/path", absolute paths, paths relative to the URDF's folder
// (base_dir for load_urdf_string), and "package://<pkg>/<rest>" resolved through
// UrdfLoadOptions::package_dirs.
//
// Start-up code: allocates, and serialises callers on one mutex (console_bridge's output handler
// is process-global).
#include <map>
#include <string>
#include <string_view>

#include "safetrack/core/expected.hpp"
#include "safetrack/core/robot_model.hpp"

namespace safetrack::robot {

struct UrdfLoadOptions {
  /// package name -> folder, for "package://" mesh names.
  std::map<std::string, std::string> package_dirs;
};

/// Loads a URDF file; meshes are resolved relative to the file's folder.
Expected<RobotModel, std::string> load_urdf_file(const std::string& path,
                                                 const UrdfLoadOptions& options = {});

/// Parses URDF text; relative mesh names are resolved relative to `base_dir`.
Expected<RobotModel, std::string> load_urdf_string(std::string_view xml,
                                                   const std::string& base_dir,
                                                   const UrdfLoadOptions& options = {});

/// Loads a triangle mesh (any assimp format) into a MeshShape, scaled per axis.
Expected<MeshShape, std::string> load_mesh(const std::string& path,
                                           const Eigen::Vector3d& scale = Eigen::Vector3d::Ones());

}  // namespace safetrack::robot
