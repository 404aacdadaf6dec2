# safetrack-eval: CLEAR-MOT metrics of tracks against the simulator's ground truth, in process or
# from a safetrack-echo recording (docs/EVALUATION.md). The metrics and the in-process runner are a
# library, so tests and other programs use them without the command line; its simulated run
# (simulation.hpp: lidars, odometry, a pipeline at the fusion rate) also drives tools/safety-eval.
add_library(safetrack_eval
  src/clear_mot.cpp
  src/ground_truth.cpp
  src/track_log.cpp
  src/evaluation.cpp
  src/simulation.cpp
  src/recording_eval.cpp
)
target_include_directories(safetrack_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_eval PUBLIC safetrack_core safetrack_driver_sim
                                     PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
safetrack_target_defaults(safetrack_eval)

add_executable(safetrack-eval main.cpp rosbag_cli.cpp)
target_link_libraries(safetrack-eval PRIVATE safetrack_eval safetrack_replay CLI11::CLI11
                                             nlohmann_json::nlohmann_json fmt::fmt)
safetrack_target_defaults(safetrack-eval)
install(TARGETS safetrack-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
