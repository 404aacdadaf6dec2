# safetrack-sick-emulator: a SICK TiM/LMS device on 127.0.0.1 (CoLa-B/CoLa-A) streaming scans of
# the simulated world, with fault injection. The core is a library so tests can run it in-process.
add_library(safetrack_sick_emulator sick_emulator.cpp)
target_include_directories(safetrack_sick_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(safetrack_sick_emulator PUBLIC safetrack_driver_sick safetrack_driver_sim
                                                     Threads::Threads)
safetrack_target_defaults(safetrack_sick_emulator)

add_executable(safetrack-sick-emulator main.cpp)
target_link_libraries(safetrack-sick-emulator PRIVATE safetrack_sick_emulator CLI11::CLI11)
safetrack_target_defaults(safetrack-sick-emulator)
install(TARGETS safetrack-sick-emulator RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
