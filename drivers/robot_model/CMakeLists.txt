# URDF -> safetrack::robot::RobotModel (core/robot_model.hpp): urdfdom parses the XML, assimp
# loads the collision meshes (STL and every format assimp reads); expat checks the XML's nesting
# before urdfdom's recursive parser sees it. Used at start-up only.
add_library(safetrack_robot_urdf src/urdf_loader.cpp)
target_include_directories(safetrack_robot_urdf PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_robot_urdf PUBLIC safetrack_core
                                           PRIVATE urdfdom::urdfdom_model assimp::assimp EXPAT::EXPAT)
safetrack_target_defaults(safetrack_robot_urdf)
