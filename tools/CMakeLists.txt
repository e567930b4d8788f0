# The one program, `rowfeed`, and the libraries it is built from, one folder each. The
# dependency direction: cli -> {stepper, plant_server} -> reports -> rig (and the layers below).
# Only the CLI library (and its own test, tests/tools) sees CLI11 and the command line;
# the others take what they need (a rig::ConfigFolder, a config folder path).
add_subdirectory(reports)
add_subdirectory(stepper)
add_subdirectory(plant_server)
add_subdirectory(cli)
