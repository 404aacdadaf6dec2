# safetrack-echo: prints safetrack DDS samples as JSON lines (docs/DDS.md, "safetrack-echo").
find_package(nlohmann_json 3 REQUIRED)

add_executable(safetrack-echo main.cpp echo_json.cpp)
target_link_libraries(safetrack-echo PRIVATE safetrack_ipc_dds CLI11::CLI11
                                             nlohmann_json::nlohmann_json)
safetrack_target_defaults(safetrack-echo)
install(TARGETS safetrack-echo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
