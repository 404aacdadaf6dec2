# SICK 2D lidars (TiM5xx/7xx, LMS1xx, LMS5xx) over CoLa-A/CoLa-B on TCP: the pure codec
# (cola, scan_data, scan_convert) and the non-blocking transport + driver (sick_driver).
add_library(safetrack_driver_sick
  src/cola.cpp
  src/scan_data.cpp
  src/scan_convert.cpp
  src/sick_driver.cpp
)
target_include_directories(safetrack_driver_sick PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(safetrack_driver_sick PUBLIC safetrack_driver_common safetrack_core)
safetrack_target_defaults(safetrack_driver_sick)
