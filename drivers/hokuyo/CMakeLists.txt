# Hokuyo scanning rangefinders (SCIP 2.0 over TCP): docs/drivers/hokuyo.md.
#
# safetrack_driver_hokuyo_codec: the pure protocol (no I/O, no clock reads): checksums, value
#   encoding, command encoders, reply framer and parsers, the device-side reply writer, the
#   conversion to LidarScan and the scan time stamps (scan_clock, over the shared estimator).
#   The emulator, the fuzz target and the benchmark use it alone.
# safetrack_driver_hokuyo: the non-blocking TCP transport and HokuyoDriver (a SensorDriver).
add_library(safetrack_driver_hokuyo_codec
  src/scip.cpp
  src/reply_framer.cpp
  src/scip_reply.cpp
  src/scip_writer.cpp
  src/scan_conversion.cpp
  src/scan_clock.cpp
)
target_include_directories(safetrack_driver_hokuyo_codec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_driver_hokuyo_codec PUBLIC safetrack_driver_common)
safetrack_target_defaults(safetrack_driver_hokuyo_codec)

add_library(safetrack_driver_hokuyo
  src/tcp_client.cpp
  src/hokuyo_driver.cpp
)
target_include_directories(safetrack_driver_hokuyo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                   PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(safetrack_driver_hokuyo PUBLIC safetrack_driver_hokuyo_codec
                                                     safetrack_driver_common)
safetrack_target_defaults(safetrack_driver_hokuyo)
