rowfeed_test(test_tools rowfeed_cli)
# test_seed_study.cpp checks the exit codes of the built program.
add_dependencies(test_tools rowfeed)
# test_cycletest_reference.cpp: `rowfeed cycletest --tray 72 --rates 16,20,24 --trays 2 --seed 1
# --json` byte for byte against tests/data/cycletest_72_seed1.json. A change that alters results
# on purpose regenerates that file with the built program (the command is in the test) and says
# so in its commit; a refactoring never does.

# Issue #14: bad input refused with one line and exit 2, failed writes exit 4, outputs whole
# or not at all (bad_input.sh, one case a group), and Ctrl-C in the stepper (step_interrupt.py).
foreach(group nesting usage numbers config recipe stepper writes atomic)
  add_test(NAME tools:bad_input:${group}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bad_input.sh $<TARGET_FILE:rowfeed> ${group})
  set_tests_properties(tools:bad_input:${group} PROPERTIES TIMEOUT 300)
endforeach()
foreach(mode pty pipe)
  add_test(NAME tools:step_interrupt:${mode}
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/step_interrupt.py $<TARGET_FILE:rowfeed> ${mode})
  # Alone on the machine: a session driven through a pty by key presses and timed reads failed
  # once in four clean-clone runs beside the rest of the suite (Ctrl-D not taken in 20 s).
  set_tests_properties(tools:step_interrupt:${mode} PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE)
endforeach()

# Issue #19: a sharded sweep on real engines, merged byte for byte equal to the unsharded run:
# a one-node Slurm started by the script (job array + dependent merge) and GNU parallel. They
# skip (77) only when the engine's packages are not installed (scripts/deps.sh --test).
foreach(engine slurm parallel)
  add_test(NAME tools:sweep_cluster:${engine}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep_cluster.sh $<TARGET_FILE:rowfeed> ${engine})
  set_tests_properties(tools:sweep_cluster:${engine} PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
                       LABELS "sweep;cluster" RUN_SERIAL TRUE)
endforeach()

# Issue #17: the DEM validation harness's small set (4 HU et al. 2022 picks at depth 34 / clamp 4
# and 4 machine picks at 24/min) through the reference and the fast engine; fails (exit 1) when
# the mean of the picks' paired differences (fast - reference) of an output is beyond
# t(0.995, 7) of its standard error (docs/dem.md, Validation harness).
add_test(NAME tools:dem_validate_small
         COMMAND $<TARGET_FILE:rowfeed> dem --validate --small --no-progress --threads 2)
set_tests_properties(tools:dem_validate_small PROPERTIES TIMEOUT 600 PROCESSORS 2 LABELS "dem")
