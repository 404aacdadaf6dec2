# Depth preprocessing (drivers/depth): self-filter, height band, grid reduction, bad frames, and
# the octree link distance against brute force, on frames simulated from
# config/robot/demo_manipulator.urdf with ground truth (demo_scene.hpp). Label core.
add_executable(depth_tests self_filter_test.cpp link_distance_test.cpp)
target_include_directories(depth_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(depth_tests PRIVATE safetrack_depth3d safetrack_depth_sim
                                          safetrack_robot_urdf safetrack_test_alloc_counter
                                          GTest::gtest_main)
target_compile_definitions(depth_tests PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(depth_tests)
gtest_discover_tests(depth_tests PROPERTIES LABELS core)

# KinectDriver without a camera (process_frame): the self-filter follows the joint input, the
# close-range distance against brute force. Label core.
add_executable(kinect_driver_tests kinect_driver_test.cpp)
target_include_directories(kinect_driver_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kinect_driver_tests PRIVATE safetrack_driver_kinect_sensor safetrack_depth_sim
                                                  safetrack_robot_urdf GTest::gtest_main)
target_compile_definitions(kinect_driver_tests PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(kinect_driver_tests)
gtest_discover_tests(kinect_driver_tests PROPERTIES LABELS core)

# Kinect conversion and a fakenect replay of simulated frames (written to a temporary folder at
# test time), into the self-filter and through KinectDriver::acquire() with a joint input. ctest
# points the loader at Debian's fakenect; without it the replay tests skip.
add_executable(kinect_fakenect_tests kinect_fakenect_test.cpp)
target_include_directories(kinect_fakenect_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(kinect_fakenect_tests PRIVATE safetrack_driver_kinect
                                                    safetrack_driver_kinect_sensor
                                                    safetrack_depth_sim safetrack_robot_urdf
                                                    GTest::gtest_main)
target_compile_definitions(kinect_fakenect_tests PRIVATE
  SAFETRACK_DEMO_URDF="${PROJECT_SOURCE_DIR}/config/robot/demo_manipulator.urdf")
safetrack_target_defaults(kinect_fakenect_tests)
gtest_discover_tests(kinect_fakenect_tests PROPERTIES LABELS fakenect
  ENVIRONMENT "LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect;FAKENECT_LOOP=0")
