# safetrack-echo: prints safetrack DDS samples as JSON lines (docs/DDS.md, "safetrack-echo").
# The JSON form is a library: safetrack-replay writes its tracks in exactly this form.
find_package(nlohmann_json 3 REQUIRED)

add_library(safetrack_echo_json echo_json.cpp)
target_include_directories(safetrack_echo_json PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(safetrack_echo_json PUBLIC safetrack_ipc_dds nlohmann_json::nlohmann_json)
safetrack_target_defaults(safetrack_echo_json)

add_executable(safetrack-echo main.cpp)
target_link_libraries(safetrack-echo PRIVATE safetrack_echo_json CLI11::CLI11)
safetrack_target_defaults(safetrack-echo)
install(TARGETS safetrack-echo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
