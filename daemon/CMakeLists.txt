# daemon: the safetrackd process. support/ is the reusable layer (config, systemd notify,
# real-time set-up, logging); safetrackd/ is the executable (main + pipeline).
add_subdirectory(support)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/safetrackd/CMakeLists.txt)
  add_subdirectory(safetrackd)
endif()

# The systemd unit. Debian expects system units in /lib/systemd/system (= lib/systemd/system
# under the /usr prefix, merged /usr). The installed copy names the installed binary and config,
# so that another prefix (e.g. /usr/local) still gets a working unit.
set(SAFETRACK_UNIT_SOURCE ${PROJECT_SOURCE_DIR}/systemd/safetrackd.service)
if(EXISTS ${SAFETRACK_UNIT_SOURCE})
  file(READ ${SAFETRACK_UNIT_SOURCE} unit_text)
  string(REPLACE "/usr/bin/safetrackd" "${CMAKE_INSTALL_FULL_BINDIR}/safetrackd" unit_text
                 "${unit_text}")
  string(REPLACE "/etc/safetrack/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/safetrack/" unit_text
                 "${unit_text}")
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/safetrackd.service CONTENT "${unit_text}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SAFETRACK_UNIT_SOURCE})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/safetrackd.service
          DESTINATION lib/systemd/system COMPONENT daemon)
  # The sensor driver's template unit (safetrack-driver@NAME, sensors of `process: separate`).
  set(SAFETRACK_DRIVER_UNIT_SOURCE ${PROJECT_SOURCE_DIR}/systemd/safetrack-driver@.service)
  file(READ ${SAFETRACK_DRIVER_UNIT_SOURCE} driver_unit_text)
  string(REPLACE "/usr/bin/safetrack-driver" "${CMAKE_INSTALL_FULL_BINDIR}/safetrack-driver"
                 driver_unit_text "${driver_unit_text}")
  string(REPLACE "/etc/safetrack/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/safetrack/" driver_unit_text
                 "${driver_unit_text}")
  file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/safetrack-driver@.service
       CONTENT "${driver_unit_text}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SAFETRACK_DRIVER_UNIT_SOURCE})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/safetrack-driver@.service
          DESTINATION lib/systemd/system COMPONENT daemon)
  # The service's system user (User=safetrack), created by systemd-sysusers at package install.
  install(FILES ${PROJECT_SOURCE_DIR}/systemd/safetrack.sysusers
          DESTINATION lib/sysusers.d RENAME safetrack.conf COMPONENT daemon)
endif()
