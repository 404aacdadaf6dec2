# safetrack-notify-listen against systemd's own systemd-notify: READY and both pings are printed,
# and a gap above the watchdog interval is flagged.
add_test(NAME notify_listen_reports_pings_and_gaps
         COMMAND safetrack-notify-listen --watchdog-ms 500 -- sh -c
                 "systemd-notify --ready --status=hello && sleep 0.2 && systemd-notify WATCHDOG=1 && sleep 0.8 && systemd-notify WATCHDOG=1")
set_tests_properties(notify_listen_reports_pings_and_gaps PROPERTIES LABELS daemon
  PASS_REGULAR_EXPRESSION "READY=1 STATUS=hello.*2 WATCHDOG=1 pings.*a gap above the 500 ms watchdog")
