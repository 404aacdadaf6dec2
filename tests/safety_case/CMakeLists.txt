# The safety case cannot drift from the suite: docs/SAFETY.md's hazard table names tests, and this
# test fails if one of them is not in ctest (renamed, deleted) or a hazard names none.
add_test(NAME safety_case_hazard_table
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_hazard_table.sh
                 ${PROJECT_SOURCE_DIR}/docs/SAFETY.md ${PROJECT_BINARY_DIR})
set_tests_properties(safety_case_hazard_table PROPERTIES LABELS docs)
# The check itself can fail: a table with an unknown test and one with an untested hazard are
# refused, each for its own reason (the message, not just any non-zero exit).
add_test(NAME safety_case_refuses_unknown_test
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_hazard_table.sh
                 ${CMAKE_CURRENT_SOURCE_DIR}/table_with_unknown_test.md ${PROJECT_BINARY_DIR})
set_tests_properties(safety_case_refuses_unknown_test PROPERTIES LABELS docs
  PASS_REGULAR_EXPRESSION "H2: 'NoSuchSuite.NoSuchTest' is not a ctest test")
add_test(NAME safety_case_refuses_untested_hazard
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_hazard_table.sh
                 ${CMAKE_CURRENT_SOURCE_DIR}/table_with_untested_hazard.md ${PROJECT_BINARY_DIR})
set_tests_properties(safety_case_refuses_untested_hazard PROPERTIES LABELS docs
  PASS_REGULAR_EXPRESSION "H1 names no test")
