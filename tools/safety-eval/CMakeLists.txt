# safetrack-safety-eval: the safety decision on the simulated scenarios, in process, against the
# simulator's ground truth (docs/SAFETY.md). The runner is a library so tests/safety_eval asserts
# on it. Reuses the evaluation's simulated run (tools/eval: eval::run_simulation).
add_library(safetrack_safety_eval src/safety_eval.cpp)
target_include_directories(safetrack_safety_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_safety_eval PUBLIC safetrack_eval safetrack_core safetrack_driver_sim
                                            PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
safetrack_target_defaults(safetrack_safety_eval)

add_executable(safetrack-safety-eval main.cpp)
target_link_libraries(safetrack-safety-eval PRIVATE safetrack_safety_eval CLI11::CLI11)
safetrack_target_defaults(safetrack-safety-eval)
install(TARGETS safetrack-safety-eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
