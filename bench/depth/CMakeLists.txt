# bench_depth: self-filter of a 640 x 480 demo frame (goal < 5 ms on one core), the octree link
# distance on a full frame, and one KinectDriver frame (self-filter + close range). Run: bench_depth --benchmark_repetitions=3 (see depth_bench.cpp).
# The scene (demo_scene.hpp) is shared with tests/depth.
add_executable(bench_depth depth_bench.cpp)
target_include_directories(bench_depth PRIVATE ${PROJECT_SOURCE_DIR}/tests/depth)
target_link_libraries(bench_depth PRIVATE safetrack_depth3d safetrack_depth_sim safetrack_robot_urdf
                                          safetrack_driver_kinect_sensor benchmark::benchmark)
target_compile_definitions(bench_depth PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(bench_depth)
