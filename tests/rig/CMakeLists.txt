rowfeed_test(test_rig rowfeed_rig)
# crash_resume.py runs the built program.
add_dependencies(test_rig rowfeed)
# Issue #18: the binary killed with SIGKILL at 20 seeded moments and restarted, on the sim
# world (replayed from its log) and on the plant-server (which keeps the machine).
foreach(mode sim modbus)
  add_test(NAME rig:crash_resume:${mode}
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/crash_resume.py $<TARGET_FILE:rowfeed> ${mode})
  set_tests_properties(rig:crash_resume:${mode} PROPERTIES TIMEOUT 900)
endforeach()
