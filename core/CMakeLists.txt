# core: pure algorithms. Links Eigen only: no I/O, threads, clocks or logging (the link graph
# enforces the room rule).
add_library(safetrack_core
  src/fusion_grid.cpp
  src/clustering.cpp
  src/fusion_cycle.cpp
  src/pose_history.cpp
  src/kalman_cv.cpp
  src/hypotheses.cpp
  src/association.cpp
  src/tracker.cpp
  src/scene_model.cpp
  src/shape_alignment.cpp
  src/prediction.cpp
  src/safety_decision.cpp
  src/safety_policy.cpp
  src/robot_model.cpp
  src/arm_envelope.cpp
  src/track_alignment.cpp
)
target_include_directories(safetrack_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_core PUBLIC Eigen3::Eigen)
safetrack_target_defaults(safetrack_core)
