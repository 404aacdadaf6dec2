# safetrack-hokuyo-emulator: an emulated Hokuyo UTM-30LX-EW / UST-10LX (SCIP 2.0 over TCP)
# streaming the simulated world, with fault injection (docs/drivers/hokuyo.md, "Emulator").
# The core is a library so that tests run it in-process on a thread.
add_library(safetrack_hokuyo_emulator src/hokuyo_emulator.cpp)
target_include_directories(safetrack_hokuyo_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_hokuyo_emulator PUBLIC safetrack_driver_hokuyo_codec
                                                       safetrack_driver_sim Threads::Threads)
safetrack_target_defaults(safetrack_hokuyo_emulator)

add_executable(safetrack-hokuyo-emulator main.cpp)
target_link_libraries(safetrack-hokuyo-emulator PRIVATE safetrack_hokuyo_emulator CLI11::CLI11)
safetrack_target_defaults(safetrack-hokuyo-emulator)
install(TARGETS safetrack-hokuyo-emulator RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
