rowfeed_test(test_tools rowfeed_cli)
# test_seed_study.cpp checks the exit codes of the built program.
add_dependencies(test_tools rowfeed)
# test_cycletest_reference.cpp: `rowfeed cycletest --tray 72 --rates 16,20,24 --trays 2 --seed 1
# --json` byte for byte against tests/data/cycletest_72_seed1.json. A change that alters results
# on purpose regenerates that file with the built program (the command is in the test) and says
# so in its commit; a refactoring never does.
