rowfeed_test(test_tools rowfeed_cli)
# test_seed_study.cpp checks the exit codes of the built program.
add_dependencies(test_tools rowfeed)
