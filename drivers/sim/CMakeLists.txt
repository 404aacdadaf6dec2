# The built-in simulated robot: a world of walking people and furniture, and simulated sensors
# that ray-cast it. Deterministic for a given scenario, seed and time.
add_library(safetrack_driver_sim
  src/sim_world.cpp
  src/sim_lidar.cpp
  src/sim_odometry.cpp
)
target_include_directories(safetrack_driver_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_driver_sim PUBLIC safetrack_driver_common safetrack_core)
safetrack_target_defaults(safetrack_driver_sim)
