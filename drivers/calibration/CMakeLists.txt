# Extrinsic calibration of a depth camera with the robot's own arm as target (issue 14): temporal
# median, the visible reference cloud (the URDF model rendered from the current estimate),
# aggregation over arm poses and registration with PCL's GeneralizedIterativeClosestPoint (or
# plain ICP), the report's metrics and refusals; plus the simulated session (true mount, Kinect-
# like noise) that the tool, the evaluation and the tests feed it with. PCL stays private.
add_library(safetrack_calibration src/temporal_median.cpp src/camera_frame.cpp
                                  src/calibration.cpp src/sim_session.cpp)
target_include_directories(safetrack_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_calibration PUBLIC safetrack_driver_depth safetrack_depth_sim
                      PRIVATE pcl_registration pcl_filters pcl_kdtree pcl_search pcl_common)
safetrack_target_defaults(safetrack_calibration)
# gcc 12 at -O2 reports a false -Warray-bounds inside Eigen's umeyama (SSE load of a Vector3f),
# instantiated by PCL's ICP (TransformationEstimationSVD): third-party code, this file only.
set_source_files_properties(src/calibration.cpp PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)
