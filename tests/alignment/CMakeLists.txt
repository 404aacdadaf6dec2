# Shape alignment (core/shape_alignment.hpp): branch and bound against brute force, the
# half-occluded static box, allocation-free calls. Label "core":  ctest -L core
add_executable(alignment_tests shape_alignment_test.cpp)
target_link_libraries(alignment_tests PRIVATE safetrack_core safetrack_test_alloc_counter
                                              GTest::gtest_main)
safetrack_target_defaults(alignment_tests)
gtest_discover_tests(alignment_tests PROPERTIES LABELS core)
