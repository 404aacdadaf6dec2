# safetrack-notify-listen: systemd's notify side for one command (READY, WATCHDOG pings) without
# systemd, for people checking a configuration on the robot.
add_executable(safetrack-notify-listen main.cpp)
target_link_libraries(safetrack-notify-listen PRIVATE CLI11::CLI11)
safetrack_target_defaults(safetrack-notify-listen)
install(TARGETS safetrack-notify-listen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
